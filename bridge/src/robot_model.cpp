#include "freefloat/bridge/robot_model.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/common/units.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace freefloat::bridge {
namespace {

void check_finite(const JointVector& q, const char* what) {
  for (int i = 0; i < kRobotJoints; ++i) {
    if (!std::isfinite(q[i])) {
      throw std::invalid_argument(std::string(what) + ": joint J" + std::to_string(i + 1) +
                                  " is not finite (" + std::to_string(q[i]) + ")");
    }
  }
}

}  // namespace

RobotModel parse_robot_model(const common::ConfigMap& map) {
  RobotModel m;
  m.name = map.required_string("name");
  m.geometry_source = map.required_string("geometry_source");
  const std::vector<common::ConfigMap> joints = map.list("joints");
  if (joints.size() != static_cast<std::size_t>(kRobotJoints)) {
    map.fail("joints", "expected " + std::to_string(kRobotJoints) + " joints, found " +
                           std::to_string(joints.size()));
  }
  const common::Range positive = common::Range::positive();
  for (int i = 0; i < kRobotJoints; ++i) {
    const common::ConfigMap& j = joints[static_cast<std::size_t>(i)];
    const std::string expected = std::string("J").append(std::to_string(i + 1));
    const std::string name = j.required_string("name");
    if (name != expected)
      j.fail("name",
             "joint " + std::to_string(i) + " must be " + expected + ", got '" + name + "'");
    JointGeometry& g = m.joints[static_cast<std::size_t>(i)];
    g.origin_xyz = j.required_vector("origin_xyz", 3);
    g.origin_rpy = j.vector("origin_rpy_deg", 3, Eigen::Vector3d::Zero()) * common::kRadPerDeg;
    const Eigen::Vector3d axis = j.required_vector("axis", 3);
    if (axis.norm() < 1e-9) j.fail("axis", "the joint axis must have non-zero length");
    g.axis = axis.normalized();
    const double lo = j.required_number("lower_deg", {-720.0, 720.0});
    const double hi = j.required_number("upper_deg", {-720.0, 720.0});
    if (!(lo < hi)) {
      j.fail("upper_deg", "must be greater than lower_deg (" + std::to_string(lo) + "), got " +
                              std::to_string(hi));
    }
    m.limits.lower[i] = lo * common::kRadPerDeg;
    m.limits.upper[i] = hi * common::kRadPerDeg;
    m.limits.max_velocity[i] =
        j.required_number("max_velocity_deg_s", positive) * common::kRadPerDeg;
    m.limits.max_acceleration[i] =
        j.required_number("max_acceleration_deg_s2", positive) * common::kRadPerDeg;
    m.limits.max_jerk[i] = j.required_number("max_jerk_deg_s3", positive) * common::kRadPerDeg;
    j.finish();
  }
  if (map.has("flange")) {
    const common::ConfigMap f = map.child("flange");
    const Eigen::Vector3d xyz = f.vector("xyz", 3, Eigen::Vector3d::Zero());
    const Eigen::Vector3d rpy =
        f.vector("rpy_deg", 3, Eigen::Vector3d::Zero()) * common::kRadPerDeg;
    f.finish();
    m.flange = Eigen::Translation3d(xyz) * (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                                            Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                            Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()));
  }
  if (map.has("opw")) {
    const common::ConfigMap o = map.child("opw");
    const char* keys[7] = {"a1", "a2", "b", "c1", "c2", "c3", "c4"};
    for (int k = 0; k < 7; ++k) m.opw[static_cast<std::size_t>(k)] = o.required_number(keys[k]);
    if (m.opw[4] <= 0.0 || m.opw[5] <= 0.0) o.fail("c2", "c2 and c3 must be positive link lengths");
    m.opw_offsets = o.vector("offsets_deg", 6, Eigen::VectorXd::Zero(6)) * common::kRadPerDeg;
    const Eigen::VectorXd signs = o.vector("sign_corrections", 6, Eigen::VectorXd::Ones(6));
    for (int i = 0; i < kRobotJoints; ++i) {
      if (signs[i] != 1.0 && signs[i] != -1.0) {
        o.fail("sign_corrections", "each entry must be 1 or -1, entry " + std::to_string(i) +
                                       " is " + std::to_string(signs[i]));
      }
    }
    m.opw_signs = signs;
    o.finish();
    m.has_opw = true;
  }
  map.finish();
  return m;
}

RobotModel load_robot_model(const std::string& path) {
  return parse_robot_model(common::ConfigMap::parse_file(path));
}

JointLimits with_controller_limits(const JointLimits& limits, const JointVector& velocity_deg_s,
                                   const JointVector& acceleration_deg_s2,
                                   const JointVector& jerk_deg_s3) {
  JointLimits out = limits;
  const auto check = [](const JointVector& v, const char* what) {
    for (int i = 0; i < kRobotJoints; ++i) {
      if (!std::isfinite(v[i]) || v[i] <= 0.0) {
        throw std::invalid_argument(std::string("controller ") + what + " limit of J" +
                                    std::to_string(i + 1) + " is " + std::to_string(v[i]) +
                                    "; a limit must be positive and finite");
      }
    }
  };
  check(velocity_deg_s, "velocity");
  check(acceleration_deg_s2, "acceleration");
  check(jerk_deg_s3, "jerk");
  for (int i = 0; i < kRobotJoints; ++i) {
    // The published speed stays an upper bound: a controller reporting more
    // than the data sheet is more likely misread than faster.
    out.max_velocity[i] = std::min(limits.max_velocity[i], velocity_deg_s[i] * common::kRadPerDeg);
    // Acceleration and jerk are not published, so the file's values are
    // conservative and the controller's may be higher; but only so much: a
    // reply far above them is more likely misread (layout, units) than
    // true, and a lower limit only makes the shaped path gentler.
    out.max_acceleration[i] = std::min(kMaxControllerLimitFactor * limits.max_acceleration[i],
                                       acceleration_deg_s2[i] * common::kRadPerDeg);
    out.max_jerk[i] = std::min(kMaxControllerLimitFactor * limits.max_jerk[i],
                               jerk_deg_s3[i] * common::kRadPerDeg);
  }
  return out;
}

WireJoints to_wire(const JointVector& q) {
  check_finite(q, "to_wire");
  WireJoints w{};
  for (int i = 0; i < kRobotJoints; ++i)
    w[static_cast<std::size_t>(i)] = static_cast<float>(q[i] / common::kRadPerDeg);
  w[2] = static_cast<float>((q[2] - q[1]) / common::kRadPerDeg);
  return w;
}

JointVector from_wire(const WireJoints& wire) {
  JointVector q;
  for (int i = 0; i < kRobotJoints; ++i)
    q[i] = double(wire[static_cast<std::size_t>(i)]) * common::kRadPerDeg;
  check_finite(q, "from_wire");
  q[2] += q[1];
  return q;
}

bool within_position_limits(const JointLimits& limits, const JointVector& q) {
  for (int i = 0; i < kRobotJoints; ++i) {
    if (!(q[i] >= limits.lower[i] && q[i] <= limits.upper[i])) return false;
  }
  return true;
}

}  // namespace freefloat::bridge
