#include "freefloat/bridge/equivalence.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/common/units.hpp"

#include <filesystem>
#include <numbers>
#include <stdexcept>

namespace freefloat::bridge {
namespace {

Eigen::Isometry3d read_transform(const common::ConfigMap& parent, const char* key) {
  if (!parent.has(key)) return Eigen::Isometry3d::Identity();
  const common::ConfigMap t = parent.child(key);
  const Eigen::Vector3d xyz = t.vector("xyz", 3, Eigen::Vector3d::Zero(), {-100.0, 100.0});
  const Eigen::Vector3d rpy = t.vector("rpy_deg", 3, Eigen::Vector3d::Zero(), {-360.0, 360.0});
  t.finish();
  return pose_from_xyz_rpy(xyz, rpy * common::kRadPerDeg);
}

JointVector read_joints(const common::ConfigMap& map, const char* key) {
  return map.vector(key, kRobotJoints, Eigen::VectorXd::Zero(kRobotJoints), {-720.0, 720.0}) *
         common::kRadPerDeg;
}

}  // namespace

EquivalenceMode parse_equivalence_mode(const std::string& text) {
  if (text == "1" || text == "inertial") return EquivalenceMode::kInertial;
  if (text == "2" || text == "base-relative") return EquivalenceMode::kBaseRelative;
  throw std::invalid_argument("kinematic equivalence mode '" + text +
                              "' is not known; use 1 (inertial, eq. 4.18-4.21) or 2 "
                              "(base-relative, eq. 4.22-4.23)");
}

Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = xyz;
  return T;
}

TestbedConfig parse_testbed_config(const common::ConfigMap& map) {
  TestbedConfig c;
  c.source = map.where("");
  c.robot_model = map.string("robot_model", c.robot_model);
  c.T_A = read_transform(map, "robot_a_base");
  c.T_B = read_transform(map, "robot_b_base");
  c.A_T_S = read_transform(map, "robot_a_from_spacecraft");
  c.B_T_S = read_transform(map, "robot_b_from_spacecraft");
  c.tool_A = read_transform(map, "robot_a_tool");
  c.tool_B = read_transform(map, "robot_b_tool");
  c.camera_in_ee = read_transform(map, "camera_in_ee");
  c.home_A = read_joints(map, "robot_a_home_deg");
  c.home_B = read_joints(map, "robot_b_home_deg");
  c.safety_margin = map.number("safety_margin", c.safety_margin, common::Range{0.05, 0.5});
  if (map.has("keep_out")) {
    for (const common::ConfigMap& box : map.list("keep_out")) {
      KeepOutBox b;
      b.name = box.required_string("name");
      b.min = box.required_vector("min", 3, {-100.0, 100.0});
      b.max = box.required_vector("max", 3, {-100.0, 100.0});
      box.finish();
      if (!(b.min.array() < b.max.array()).all()) {
        throw common::ConfigError(box.where("max") + ": keep-out box '" + b.name +
                                  "' needs min < max on every axis");
      }
      c.keep_out.push_back(std::move(b));
    }
  }
  c.min_separation_m = map.number("min_separation_m", 0.0, common::Range{0.0, 5.0});
  map.finish();
  return c;
}

TestbedConfig load_testbed_config(const std::string& path) {
  TestbedConfig c = parse_testbed_config(common::ConfigMap::parse_file(path));
  c.source = path;
  return c;
}

std::string robot_model_path(const TestbedConfig& config) {
  const std::filesystem::path model(config.robot_model);
  if (model.is_absolute()) return model.string();
  return (std::filesystem::path(config.source).parent_path() / model).string();
}

Eigen::Isometry3d robot_a_tool_pose(const TestbedConfig& c, EquivalenceMode mode,
                                    const Eigen::Isometry3d& T_EE, const Eigen::Isometry3d& T_S) {
  if (mode == EquivalenceMode::kInertial) return c.T_A.inverse() * T_EE;  // eq. 4.18
  return c.A_T_S * T_S.inverse() * T_EE;                                  // eq. 4.22
}

Eigen::Isometry3d robot_b_tool_pose(const TestbedConfig& c, EquivalenceMode mode,
                                    const Eigen::Isometry3d& T_T, const Eigen::Isometry3d& T_S) {
  if (mode == EquivalenceMode::kInertial) return c.T_B.inverse() * T_T;  // eq. 4.20
  return c.B_T_S * T_S.inverse() * T_T;                                  // eq. 4.23
}

Eigen::Isometry3d robot_a_flange(const TestbedConfig& c, EquivalenceMode mode,
                                 const Eigen::Isometry3d& T_EE, const Eigen::Isometry3d& T_S) {
  return robot_a_tool_pose(c, mode, T_EE, T_S) * c.tool_A.inverse();
}

Eigen::Isometry3d robot_b_flange(const TestbedConfig& c, EquivalenceMode mode,
                                 const Eigen::Isometry3d& T_T, const Eigen::Isometry3d& T_S) {
  return robot_b_tool_pose(c, mode, T_T, T_S) * c.tool_B.inverse();
}

}  // namespace freefloat::bridge
