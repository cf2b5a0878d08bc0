// IK continuity along a path (kinematics.hpp continue_path, mission.hpp
// plan_robot), on synthetic flange paths with a spinning wrist: the cause of
// a refused trained snapshot ("IK jump 68.7 deg on J2"), where a
// briefly trained policy spins the simulated wrist roll. The flange turns
// about its own axis; the robot must follow on one branch with J6 unwrapped
// across ±180°, slow down for a spin faster than J6, and refuse, naming the
// joint and its range, a spin that winds J6 past its range end.
#include "bridge_test_util.hpp"
#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/mission.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>
#include <vector>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;
using testing::kDeg;

using testing::kin;

// Minimum-jerk progress 0 -> 1 (a simulated motion starts and ends at rest).
double min_jerk(double u) { return u * u * u * (10 - 15 * u + 6 * u * u); }
double turn_at(double total_deg, int k, int steps) {
  return total_deg * min_jerk(double(k) / steps);
}

// The flange at q0, turned about its own z axis by `total_deg` over `steps`
// 25 ms steps (peak rate 1.875 x the mean).
std::vector<Eigen::Isometry3d> spinning_flange(const JointVector& q0, double total_deg, int steps) {
  std::vector<Eigen::Isometry3d> path;
  const Eigen::Isometry3d T0 = kin().forward(q0);
  for (int k = 0; k <= steps; ++k) {
    path.push_back(
        T0 * Eigen::AngleAxisd(turn_at(total_deg, k, steps) * kDeg, Eigen::Vector3d::UnitZ()));
  }
  return path;
}

JointVector start_pose() {
  JointVector q;
  q << 10 * kDeg, 20 * kDeg, 10 * kDeg, 30 * kDeg, -60 * kDeg, 170 * kDeg;
  return q;
}

TEST(PathContinuity, ContinuePathUnwrapsJ6AcrossHalfATurn) {
  // From J6 = -179°, the flange turned 4° about its z axis is J6 = -183°
  // (J6 turns about -z), which the OPW solver returns as +177°: the
  // continuation is the unwrapped -183°, not a 356° jump.
  JointVector prev = start_pose();
  prev[5] = -179 * kDeg;  // flange about +z turns J6 the other way (axis -z)
  const Eigen::Isometry3d T =
      kin().forward(prev) * Eigen::AngleAxisd(4 * kDeg, Eigen::Vector3d::UnitZ());
  const PathStep c = kin().continue_path(T, prev);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_NEAR(c.q[5], -183 * kDeg, 1e-6);
  EXPECT_LT((c.q.head<5>() - prev.head<5>()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(c.move_time_s, 4 * kDeg / (720 * kDeg), 1e-6);
  EXPECT_EQ(c.limiting_joint, 5);
  EXPECT_LT(position_error(kin().forward(c.q), T), 1e-6);
  EXPECT_LT(orientation_error(kin().forward(c.q), T), 1e-6);
}

TEST(PathContinuity, SpinningWristIsFollowedOnOneBranchWithJ6Unwrapped) {
  // 360° about the flange axis in 1.8 s (peak 375 °/s, J6 does 720):
  // J6 sweeps a full turn through ±180°, J1..J5 stay where they are.
  const auto path = spinning_flange(start_pose(), 360.0, 72);
  MissionOptions o;
  const RobotPlan p = plan_robot(path, kin(), start_pose(), o, "robot A");
  ASSERT_EQ(p.waypoints.size(), path.size());
  for (std::size_t k = 0; k < path.size(); ++k) {
    EXPECT_LT((p.waypoints[k].head<5>() - start_pose().head<5>()).cwiseAbs().maxCoeff(), 1e-6)
        << "branch change at step " << k;
    EXPECT_LT(position_error(kin().forward(p.waypoints[k]), path[k]), 1e-6);
    EXPECT_LT(orientation_error(kin().forward(p.waypoints[k]), path[k]), 1e-6);
    if (k > 0) {
      EXPECT_NEAR(std::abs(p.waypoints[k][5] - p.waypoints[k - 1][5]),
                  (turn_at(360, int(k), 72) - turn_at(360, int(k) - 1, 72)) * kDeg, 1e-6)
          << "J6 jumps at step " << k;
    }
  }
  EXPECT_NEAR(std::abs(p.waypoints.back()[5] - p.waypoints.front()[5]), 360 * kDeg, 1e-6);
  EXPECT_LT(p.time_scale, 1.1);  // at most a little slowing for the quintic's jerk
}

TEST(PathContinuity, SpinFasterThanJ6IsSlowedDown) {
  // 200° in 0.2 s: peak 1875 °/s, 2.6 x J6's 720 °/s: followed, slowed at
  // least that much (more for acceleration and jerk).
  const auto path = spinning_flange(start_pose(), 200.0, 8);
  MissionOptions o;
  const RobotPlan p = plan_robot(path, kin(), start_pose(), o, "robot A");
  const double peak_step = turn_at(200, 4, 8) - turn_at(200, 3, 8);  // deg per 25 ms
  EXPECT_GE(p.time_scale, peak_step / 0.025 / 720.0 / (1.0 - o.safety_margin) - 1e-6);
  EXPECT_LE(p.peak_velocity_ratio, 1.0);
  EXPECT_LE(p.peak_acceleration_ratio, 1.0);
  EXPECT_LE(p.peak_jerk_ratio, 1.0);
  for (std::size_t k = 1; k < p.waypoints.size(); ++k) {
    EXPECT_NEAR(std::abs(p.waypoints[k][5] - p.waypoints[k - 1][5]),
                (turn_at(200, int(k), 8) - turn_at(200, int(k) - 1, 8)) * kDeg, 1e-6);
  }
}

TEST(PathContinuity, WindingJ6PastItsRangeIsRefusedNamingTheJoint) {
  // Two turns: no branch keeps J6 inside ±270° (the flipped wrist shifts it
  // by 180° only), and the in-range alternative is a jump: refused.
  const auto path = spinning_flange(start_pose(), 720.0, 144);
  MissionOptions o;
  try {
    (void)plan_robot(path, kin(), start_pose(), o, "robot A");
    ADD_FAILURE() << "a two-turn wrist spin was planned";
  } catch (const MissionError& e) {
    EXPECT_THAT(e.what(), HasSubstr("robot A: cannot follow the simulated path"));
    EXPECT_THAT(e.what(), HasSubstr("needs J6 at"));
    EXPECT_THAT(e.what(), HasSubstr("outside its range [-270, 270] deg"));
    EXPECT_THAT(e.what(), HasSubstr("Nothing was sent"));
  }
  // Faster than any slowing can follow: 300° in 0.1 s, up to 119° in one
  // step (4760 °/s, 6.6 x J6: beyond max_time_scale 5). (Above 180° per
  // step the sampled poses could not even tell the direction.)
  o.safety.max_time_scale = 5;
  try {
    (void)plan_robot(spinning_flange(start_pose(), 300.0, 4), kin(), start_pose(), o, "robot A");
    ADD_FAILURE() << "a 6000 deg/s spin was planned";
  } catch (const MissionError& e) {
    EXPECT_THAT(e.what(), HasSubstr("the path is faster than the robot"));
    EXPECT_THAT(e.what(), HasSubstr("J6 would move"));
  }
}

TEST(PathContinuity, TheStartBranchIsChosenForTheWholePath) {
  // The flange turns 0.9 turns the way that raises J6 (J6's axis is the
  // flange's -z): +324°. From the live J6 = 170° that ends at 494°, outside
  // ±270°; the same pose with J6 = 170° - 360° = -190° ends at 134°, inside.
  // The plan must start from the whole-turn shifted solution, not the nearest.
  const auto path = spinning_flange(start_pose(), -324.0, 72);
  MissionOptions o;
  const RobotPlan p = plan_robot(path, kin(), start_pose(), o, "robot A");
  ASSERT_EQ(p.waypoints.size(), path.size());
  EXPECT_NEAR(p.waypoints.front()[5], start_pose()[5] - 360 * kDeg, 1e-6);
  EXPECT_NEAR(p.waypoints.back()[5], start_pose()[5] - 360 * kDeg + 324 * kDeg, 1e-6);
}

}  // namespace
}  // namespace freefloat::bridge
