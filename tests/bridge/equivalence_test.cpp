#include "freefloat/bridge/equivalence.hpp"
#include "freefloat/common/config.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <string>

namespace fb = freefloat::bridge;

namespace {

constexpr double kPi = std::numbers::pi;

std::string testbed_path() {
  return std::string(FREEFLOAT_SOURCE_DIR) + "/configs/testbed/testbed.yaml";
}

Eigen::Isometry3d pose(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

Eigen::Matrix3d Ry(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

void expect_pose(const Eigen::Isometry3d& got, const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  EXPECT_LT((got.translation() - p).norm(), 1e-12) << got.translation().transpose();
  EXPECT_LT((got.linear() - R).norm(), 1e-12) << "\n" << got.linear();
}

}  // namespace

TEST(Equivalence, LoadsTheTestbedFile) {
  const fb::TestbedConfig c = fb::load_testbed_config(testbed_path());
  expect_pose(c.T_A, {-0.3, 0, 0.6}, Eigen::Matrix3d::Identity());
  expect_pose(c.T_B, {2.4, 0, 0.6}, Rz(kPi));
  // Mode 2's constants are chosen equal to T_A^-1, T_B^-1 (comment in the file).
  EXPECT_LT((c.A_T_S.matrix() - c.T_A.inverse().matrix()).norm(), 1e-12);
  EXPECT_LT((c.B_T_S.matrix() - c.T_B.inverse().matrix()).norm(), 1e-12);
  EXPECT_NEAR(c.home_A[4], -kPi / 4, 1e-12);
  EXPECT_EQ(fb::robot_model_path(c),
            std::string(FREEFLOAT_SOURCE_DIR) + "/configs/testbed/m20id25.yaml");
}

TEST(Equivalence, RejectsUnknownKeysAndBadModes) {
  try {
    fb::parse_testbed_config(freefloat::common::ConfigMap::parse(
        "robot_a_base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0], scale: 2}\n", "tb.yaml"));
    FAIL() << "unknown key accepted";
  } catch (const freefloat::common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("scale"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fb::parse_testbed_config(
                   freefloat::common::ConfigMap::parse("robot_c_base: {}\n", "tb.yaml")),
               freefloat::common::ConfigError);
  EXPECT_EQ(fb::parse_equivalence_mode("1"), fb::EquivalenceMode::kInertial);
  EXPECT_EQ(fb::parse_equivalence_mode("base-relative"), fb::EquivalenceMode::kBaseRelative);
  try {
    fb::parse_equivalence_mode("3");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("use 1"), std::string::npos);
  }
}

TEST(Equivalence, Mode1HandComputed) {
  const fb::TestbedConfig c = fb::load_testbed_config(testbed_path());
  const auto mode = fb::EquivalenceMode::kInertial;
  // The reach target pose: (1, 0, 1), z axis along +x (Ry(90°)).
  const Eigen::Isometry3d T_EE = pose({1, 0, 1}, Ry(kPi / 2));
  const Eigen::Isometry3d T_S = pose({0.5, -0.2, 0.1}, Rz(0.3));  // ignored in mode 1
  // ^A T_EE = T_A^-1 T_EE: shifted by (0.3, 0, -0.6).
  expect_pose(fb::robot_a_tool_pose(c, mode, T_EE, T_S), {1.3, 0, 0.4}, Ry(kPi / 2));
  // The flange sits 0.15 m behind the grasp point along the tool z (+x here).
  expect_pose(fb::robot_a_flange(c, mode, T_EE, T_S), {1.15, 0, 0.4}, Ry(kPi / 2));
  // Robot B at (2.4, 0, 0.6) turned 180° about z: the §7.6 target estimate.
  const Eigen::Isometry3d T_T = pose({1.095, 0.151, 0.6384}, Ry(kPi / 2));
  expect_pose(fb::robot_b_tool_pose(c, mode, T_T, T_S), {1.305, -0.151, 0.0384},
              Rz(-kPi) * Ry(kPi / 2));
  // Mock-up tool: 0.2 m out and flipped, so the flange z points away from B (+x).
  const Eigen::Isometry3d fB = fb::robot_b_flange(c, mode, T_T, T_S);
  expect_pose(fB, {1.105, -0.151, 0.0384}, Rz(-kPi) * Ry(kPi / 2) * Ry(kPi));
  EXPECT_LT((fB.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-12);
}

TEST(Equivalence, Mode2HandComputed) {
  const fb::TestbedConfig c = fb::load_testbed_config(testbed_path());
  const auto mode = fb::EquivalenceMode::kBaseRelative;
  const Eigen::Isometry3d T_EE = pose({1, 0, 1}, Ry(kPi / 2));
  // Base at its initial pose: mode 2 equals mode 1 with this file.
  expect_pose(fb::robot_a_tool_pose(c, mode, T_EE, Eigen::Isometry3d::Identity()), {1.3, 0, 0.4},
              Ry(kPi / 2));
  // Base translated by d: the EE relative to the base moves by -d.
  expect_pose(
      fb::robot_a_tool_pose(c, mode, T_EE, pose({0.1, 0.2, -0.05}, Eigen::Matrix3d::Identity())),
      {1.2, -0.2, 0.45}, Ry(kPi / 2));
  // Base turned 90° about z: T_S^-1 T_EE = (Rz(-90)·p, Rz(-90)·R) = ((0, -1, 1), ...), then ^A T_S.
  const Eigen::Isometry3d T_S = pose({0, 0, 0}, Rz(kPi / 2));
  expect_pose(fb::robot_a_tool_pose(c, mode, T_EE, T_S), {0.3, -1, 0.4},
              Rz(-kPi / 2) * Ry(kPi / 2));
  // Robot B likewise: ^B T_T = ^B T_S T_S^-1 T_T.
  const Eigen::Isometry3d T_T = pose({1.095, 0.151, 0.6384}, Ry(kPi / 2));
  const Eigen::Isometry3d b = fb::robot_b_tool_pose(c, mode, T_T, T_S);
  const Eigen::Vector3d rel = Rz(-kPi / 2) * Eigen::Vector3d(1.095, 0.151, 0.6384);
  expect_pose(b, Rz(kPi) * rel + Eigen::Vector3d(2.4, 0, -0.6),
              Rz(kPi) * Rz(-kPi / 2) * Ry(kPi / 2));
  // And the flange is the tool pose times tool_B^-1.
  EXPECT_LT(
      (fb::robot_b_flange(c, mode, T_T, T_S).matrix() - (b * c.tool_B.inverse()).matrix()).norm(),
      1e-12);
}

TEST(Equivalence, PoseFromXyzRpyIsZyx) {
  const Eigen::Isometry3d T = fb::pose_from_xyz_rpy({1, 2, 3}, {0.1, 0.2, 0.3});
  const Eigen::Matrix3d R =
      Rz(0.3) * Ry(0.2) * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
  expect_pose(T, {1, 2, 3}, R);
}
