#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/random.hpp"

#include "bridge_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace fb = freefloat::bridge;
using fb::JointVector;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using fb::testing::kin;  // the shipped testbed's robot (configs/testbed/m20id25.yaml)

JointVector deg(double a, double b, double c, double d, double e, double f) {
  JointVector q;
  q << a, b, c, d, e, f;
  return q * kDeg;
}

// A random configuration inside the limits, kept `inset` rad from each end
// and away from the wrist singularity (|J5| > 0.1 rad).
JointVector random_q(freefloat::common::Rng& rng, double inset = 0.05) {
  const fb::JointLimits& lim = kin().model().limits;
  JointVector q;
  for (int j = 0; j < 6; ++j) q[j] = rng.uniform(lim.lower[j] + inset, lim.upper[j] - inset);
  if (std::abs(q[4]) < 0.1) q[4] = q[4] < 0 ? -0.1 - rng.uniform() : 0.1 + rng.uniform();
  return q;
}

}  // namespace

TEST(RobotModel, LoadsPublishedNumbers) {
  const fb::RobotModel& m = kin().model();
  EXPECT_EQ(m.name, "fanuc-m20id25");
  EXPECT_NE(m.geometry_source.find("fanuc_m20id_support"), std::string::npos);
  EXPECT_NEAR(m.limits.lower[2], -190.0 * kDeg, 1e-12);
  EXPECT_NEAR(m.limits.upper[2], 268.4 * kDeg, 1e-12);
  EXPECT_NEAR(m.limits.max_velocity[5], 720.0 * kDeg, 1e-12);
  ASSERT_TRUE(m.has_opw);
  // The published reach: a1 + c2 + sqrt(c3^2 + a2^2) = 1.8306 m.
  EXPECT_NEAR(m.opw[0] + m.opw[4] + std::hypot(m.opw[5], m.opw[1]), 1.8306, 5e-5);
}

// The controller's limits replace the file's, within bounds: velocity never
// above the published one, acceleration and jerk at most 4x the file's
// conservative values (a reply far above them is misread, not true).
TEST(RobotModel, ControllerLimitsAreUsedButCapped) {
  const fb::JointLimits& file = kin().model().limits;
  const JointVector low = JointVector::Constant(10.0), huge = JointVector::Constant(1e7);
  const fb::JointLimits tight = fb::with_controller_limits(file, low, low, low);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(tight.max_velocity[i], 10.0 * kDeg, 1e-12) << i;
    EXPECT_NEAR(tight.max_acceleration[i], 10.0 * kDeg, 1e-12) << i;
    EXPECT_NEAR(tight.max_jerk[i], 10.0 * kDeg, 1e-12) << i;
  }
  const fb::JointLimits wild = fb::with_controller_limits(file, huge, huge, huge);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(wild.max_velocity[i], file.max_velocity[i]) << i;
    EXPECT_NEAR(wild.max_acceleration[i], fb::kMaxControllerLimitFactor * file.max_acceleration[i],
                1e-9)
        << i;
    EXPECT_NEAR(wild.max_jerk[i], fb::kMaxControllerLimitFactor * file.max_jerk[i], 1e-9) << i;
  }
  JointVector bad = low;
  bad[3] = std::nan("");
  EXPECT_THROW(fb::with_controller_limits(file, low, bad, low), std::invalid_argument);
}

TEST(RobotModel, RejectsBadFilesNamingTheKey) {
  const std::string good = R"(name: r
geometry_source: test
joints:
  - {name: J1, origin_xyz: [0, 0, 0.4], axis: [0, 0, 1], lower_deg: -10, upper_deg: 10, max_velocity_deg_s: 1, max_acceleration_deg_s2: 1, max_jerk_deg_s3: 1}
)";
  try {
    fb::parse_robot_model(freefloat::common::ConfigMap::parse(good, "t.yaml"));
    FAIL() << "one joint accepted";
  } catch (const freefloat::common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("6 joints"), std::string::npos) << e.what();
  }
  std::string joints;
  for (int i = 1; i <= 6; ++i) {
    joints += "  - {name: J" + std::to_string(i) +
              ", origin_xyz: [0, 0, 0.4], axis: [0, 0, 1], lower_deg: 10, upper_deg: " +
              (i == 4 ? "-10" : "20") +
              ", max_velocity_deg_s: 1, max_acceleration_deg_s2: 1, max_jerk_deg_s3: 1}\n";
  }
  try {
    fb::parse_robot_model(freefloat::common::ConfigMap::parse(
        "name: r\ngeometry_source: t\njoints:\n" + joints, "t.yaml"));
    FAIL() << "lower > upper accepted";
  } catch (const freefloat::common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("upper_deg"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fb::load_robot_model("/nonexistent/robot.yaml"), freefloat::common::ConfigError);
}

TEST(RobotModel, WireConversionIsJ3RelativeToJ2InDegrees) {
  const JointVector q = deg(10, 20, 50, -30, 40, 170);
  const fb::WireJoints w = fb::to_wire(q);
  EXPECT_NEAR(w[0], 10.0f, 1e-4);
  EXPECT_NEAR(w[1], 20.0f, 1e-4);
  EXPECT_NEAR(w[2], 30.0f, 1e-4);  // J3 - J2
  EXPECT_NEAR(w[5], 170.0f, 1e-4);
  EXPECT_EQ(w[6], 0.0f);
  EXPECT_EQ(w[8], 0.0f);
  const JointVector back = fb::from_wire(w);
  EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-6);
  JointVector bad = q;
  bad[3] = std::nan("");
  EXPECT_THROW(fb::to_wire(bad), std::invalid_argument);
  fb::WireJoints wbad = w;
  wbad[4] = INFINITY;
  EXPECT_THROW(fb::from_wire(wbad), std::invalid_argument);
}

TEST(Kinematics, ZeroPoseFlangeFromUrdfNumbers) {
  // Zero pose: x = 0.075 + 0.890 + 0.09, z = 0.425 + 0.840 + 0.215; the
  // flange z axis along the base +x (J3's origin pitch of 90°).
  const Eigen::Isometry3d T = kin().forward(JointVector::Zero());
  EXPECT_LT((T.translation() - Eigen::Vector3d(1.055, 0.0, 1.48)).norm(), 1e-12);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT((T.linear() - R).norm(), 1e-12);
}

TEST(Kinematics, HandComputedPoses) {
  // J1 = 90°: the zero pose turned about z.
  EXPECT_LT((kin().forward(deg(90, 0, 0, 0, 0, 0)).translation() - Eigen::Vector3d(0, 1.055, 1.48))
                .norm(),
            1e-12);
  // J2 = 90°: upper arm horizontal forward, forearm pointing down:
  // x = 0.075 + 0.84 + 0.215, z = 0.425 - 0.89 - 0.09.
  EXPECT_LT((kin().forward(deg(0, 90, 0, 0, 0, 0)).translation() - Eigen::Vector3d(1.13, 0, -0.555))
                .norm(),
            1e-12);
  // J3 = 90° (about -y): forearm straight up: x = 0.075 - 0.215, z = 0.425 + 0.84 + 0.98.
  const Eigen::Isometry3d T3 = kin().forward(deg(0, 0, 90, 0, 0, 0));
  EXPECT_LT((T3.translation() - Eigen::Vector3d(-0.14, 0, 2.245)).norm(), 1e-12);
  EXPECT_LT((T3.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);  // flange z up
  // J5 = 90° (about -y) at the zero pose: the 0.09 m flange offset turns from +x to +z.
  EXPECT_LT((kin().forward(deg(0, 0, 0, 0, 90, 0)).translation() - Eigen::Vector3d(0.965, 0, 1.57))
                .norm(),
            1e-12);
  // J6 only spins the flange about its own axis.
  const Eigen::Isometry3d T6 = kin().forward(deg(0, 0, 0, 0, 0, 77));
  EXPECT_LT((T6.translation() - Eigen::Vector3d(1.055, 0, 1.48)).norm(), 1e-12);
  EXPECT_LT((T6.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  // frames() ends at the flange.
  const JointVector q = deg(12, -30, 45, 80, -60, 200);
  EXPECT_LT((kin().frames(q)[6].matrix() - kin().forward(q).matrix()).norm(), 1e-12);
}

TEST(Kinematics, AnalyticOpwMatchesTheUrdfChain) {
  freefloat::common::Rng rng(11);
  for (int n = 0; n < 200; ++n) {
    const JointVector q = random_q(rng);
    const Eigen::Isometry3d T = kin().forward(q);
    const std::vector<JointVector> sols = kin().inverse_analytic(T);
    ASSERT_FALSE(sols.empty());
    bool found = false;
    for (const JointVector& s : sols) {
      const Eigen::Isometry3d R = kin().forward(s);
      EXPECT_LT(fb::position_error(R, T), 1e-9) << "analytic branch off the pose, sample " << n;
      EXPECT_LT(fb::orientation_error(R, T), 1e-9);
      JointVector d = s - q;
      for (int j = 0; j < 6; ++j) d[j] = std::remainder(d[j], 2 * std::numbers::pi);
      if (d.cwiseAbs().maxCoeff() < 1e-7) found = true;
    }
    EXPECT_TRUE(found) << "the generating configuration is not among the OPW branches, sample "
                       << n;
  }
}

TEST(Kinematics, RoundTripOnRandomReachablePoses) {
  freefloat::common::Rng rng(3);
  const fb::JointLimits& lim = kin().model().limits;
  for (int n = 0; n < 40; ++n) {
    const JointVector q = random_q(rng);
    const Eigen::Isometry3d T = kin().forward(q);
    JointVector ref = q;
    for (int j = 0; j < 6; ++j) ref[j] += rng.uniform(-0.02, 0.02);
    const fb::IkResult r = kin().inverse(T, ref);
    ASSERT_TRUE(r) << r.error;
    for (const fb::IkSolution& s : r.solutions) {
      const Eigen::Isometry3d R = kin().forward(s.q);
      EXPECT_LT(fb::position_error(R, T), 1e-6);
      EXPECT_LT(fb::orientation_error(R, T), 1e-6);
      EXPECT_TRUE(fb::within_position_limits(lim, s.q));
    }
    // The closest solution to a reference near q is q itself.
    EXPECT_LT((r.best() - q).cwiseAbs().maxCoeff(), 1e-5) << "sample " << n;
    for (std::size_t i = 1; i < r.solutions.size(); ++i) {
      EXPECT_LE(r.solutions[i - 1].distance, r.solutions[i].distance);
    }
  }
}

TEST(Kinematics, FindsSeveralBranchesAndFullTurnAlternatives) {
  const JointVector q = deg(20, 10, 20, 30, -50, 100);
  const fb::IkResult r = kin().inverse(kin().forward(q), q);
  ASSERT_TRUE(r) << r.error;
  // Elbow/wrist branches plus J4/J6 shifted by ±360° inside their ±200°/±270° ranges.
  EXPECT_GE(r.solutions.size(), 4u);
  bool j6_shift = false;
  for (const fb::IkSolution& s : r.solutions) {
    if (std::abs(s.q[5] - (q[5] - 2 * std::numbers::pi)) < 1e-6 &&
        (s.q.head<5>() - q.head<5>()).norm() < 1e-6) {
      j6_shift = true;
    }
  }
  EXPECT_TRUE(j6_shift);
}

TEST(Kinematics, UnreachablePoseGivesAClearError) {
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.5);
  const fb::IkResult r = kin().inverse(far, JointVector::Zero());
  EXPECT_FALSE(r);
  EXPECT_NE(r.error.find("unreachable"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("residual"), std::string::npos) << r.error;
  EXPECT_GT(r.best_position_residual, 1.0);
  EXPECT_THROW(kin().inverse_or_throw(far, JointVector::Zero()), fb::IkError);
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().x() = std::nan("");
  EXPECT_FALSE(kin().inverse(nan, JointVector::Zero()));
}

TEST(Kinematics, LocalSolveWithoutAnalyticSeedsStaysOnTheBranch) {
  freefloat::common::Rng rng(5);
  fb::IkOptions local;
  local.analytic_seeds = false;
  local.perturbed_seeds = 0;
  for (int n = 0; n < 50; ++n) {
    const JointVector q = random_q(rng, 0.2);
    JointVector ref = q;
    for (int j = 0; j < 6; ++j) ref[j] += rng.uniform(-0.05, 0.05);
    const fb::IkResult r = kin().inverse(kin().forward(q), ref, local);
    ASSERT_TRUE(r) << r.error;
    EXPECT_LT((r.best() - q).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(Kinematics, PoseReachableOnlyOutsideTheLimitsIsRefused) {
  // J2 = 165° is beyond its -100..160° range, and no other branch reaches
  // this pose (the arm leaning far forward and down) inside the limits.
  const JointVector q = deg(0, 165, 0, 0, 0, 0);
  const fb::IkResult r = kin().inverse(kin().forward(q), JointVector::Zero());
  ASSERT_FALSE(r) << "solution found: " << r.best().transpose();
  EXPECT_NE(r.error.find("only outside the joint limits"), std::string::npos) << r.error;
}
