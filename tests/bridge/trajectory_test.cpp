#include "freefloat/bridge/trajectory.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/common/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace fb = freefloat::bridge;
using fb::JointVector;

namespace {

fb::ShapingOptions options(double cycle) {
  fb::ShapingOptions o;
  o.cycle_s = cycle;
  o.approach_limits =
      fb::load_robot_model(std::string(FREEFLOAT_SOURCE_DIR) + "/configs/testbed/m20id25.yaml")
          .limits;
  return o;
}

// A smooth-ish random walk of joint waypoints every 25 ms (~1 rad/s).
std::vector<JointVector> random_path(std::uint64_t seed, int n) {
  freefloat::common::Rng rng(seed);
  std::vector<JointVector> w;
  JointVector q, v = JointVector::Zero();
  for (int j = 0; j < 6; ++j) q[j] = rng.uniform(-1.0, 1.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 6; ++j) v[j] = 0.9 * v[j] + 0.1 * rng.uniform(-1.0, 1.0);
    q += 0.025 * v;
    w.push_back(q);
  }
  return w;
}

// max over samples and joints of |x_{k+1} - x_k|.
double max_step(const std::vector<JointVector>& x) {
  double m = 0.0;
  for (std::size_t k = 1; k < x.size(); ++k)
    m = std::max(m, (x[k] - x[k - 1]).cwiseAbs().maxCoeff());
  return m;
}

}  // namespace

TEST(Trajectory, StartsAtLiveEndsOnLastWaypointAtRest) {
  const std::vector<JointVector> w = random_path(1, 80);
  const JointVector live = w.front() + JointVector::Constant(0.3);
  const fb::JointTrajectory t = fb::shape_trajectory(live, w, options(0.008));
  ASSERT_GT(t.size(), 80u * 3);
  EXPECT_EQ(t.position.front(), live);
  // The path ends moving: the stop segment runs on a little past the last waypoint.
  EXPECT_LT((t.position.back() - w.back()).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_LT((t.position.back() - t.position[t.size() - 2]).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT(t.velocity.front().norm() + t.acceleration.front().norm(), 1e-12);
  EXPECT_LT(t.velocity.back().norm() + t.acceleration.back().norm(), 1e-12);
  // The approach ends on a whole cycle and lasts at least min_approach_s.
  EXPECT_GE(t.waypoint_time.front(), 0.5 - 1e-12);
  EXPECT_NEAR(std::remainder(t.waypoint_time.front(), 0.008), 0.0, 1e-12);
  EXPECT_NEAR(t.waypoint_time.back() - t.waypoint_time.front(), 79 * 0.025, 1e-12);
  EXPECT_GT(t.duration_s(), t.waypoint_time.back());
  // A path that ends at rest stops exactly on its last waypoint.
  std::vector<JointVector> still = w;
  still.push_back(w.back());
  still.push_back(w.back());
  const fb::JointTrajectory s = fb::shape_trajectory(live, still, options(0.008));
  EXPECT_EQ(s.position.back(), w.back());
  EXPECT_NEAR(s.duration_s(), std::ceil(s.waypoint_time.back() / 0.008 - 1e-9) * 0.008, 1e-12);
}

TEST(Trajectory, PassesThroughEveryWaypoint) {
  // 5 ms divides 25 ms, so every waypoint falls on a sample.
  const std::vector<JointVector> w = random_path(2, 40);
  const fb::JointTrajectory t = fb::shape_trajectory(w.front(), w, options(0.005));
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_LT((t.position[t.waypoint_sample[i]] - w[i]).cwiseAbs().maxCoeff(), 1e-12)
        << "waypoint " << i;
  }
}

TEST(Trajectory, PositionVelocityAccelerationAreContinuous) {
  // Halving the sampling step halves the largest sample-to-sample change of a
  // continuous signal; a jump would not shrink.
  const std::vector<JointVector> w = random_path(3, 60);
  const JointVector live = w.front() - JointVector::Constant(0.2);
  const fb::JointTrajectory a = fb::shape_trajectory(live, w, options(0.001));
  const fb::JointTrajectory b = fb::shape_trajectory(live, w, options(0.0005));
  for (const auto& [x, y, name] : {std::tuple{&a.position, &b.position, "position"},
                                   std::tuple{&a.velocity, &b.velocity, "velocity"},
                                   std::tuple{&a.acceleration, &b.acceleration, "acceleration"}}) {
    const double sa = max_step(*x), sb = max_step(*y);
    EXPECT_GT(sa, 0.0);
    EXPECT_LT(sb, 0.6 * sa) << name << " is not continuous: " << sa << " -> " << sb;
  }
  // The analytic velocity agrees with finite differences of the positions.
  for (std::size_t k = 1; k < a.size(); ++k) {
    const JointVector fd = (a.position[k] - a.position[k - 1]) / a.cycle_s;
    const JointVector mid = 0.5 * (a.velocity[k] + a.velocity[k - 1]);
    ASSERT_LT((fd - mid).cwiseAbs().maxCoeff(), 1e-3) << "sample " << k;
  }
}

TEST(Trajectory, ApproachRespectsTheApproachLimits) {
  const fb::ShapingOptions o = options(0.004);
  std::vector<JointVector> w = {JointVector::Constant(1.5)};
  const JointVector live = JointVector::Constant(-1.5);
  const fb::JointTrajectory t = fb::shape_trajectory(live, w, o);
  for (std::size_t k = 0; k < t.size(); ++k) {
    for (int j = 0; j < 6; ++j) {
      ASSERT_LE(std::abs(t.velocity[k][j]),
                o.approach_fraction * o.approach_limits.max_velocity[j] * 1.001);
      ASSERT_LE(std::abs(t.acceleration[k][j]),
                o.approach_fraction * o.approach_limits.max_acceleration[j] * 1.001);
    }
  }
  EXPECT_EQ(t.position.back(), w.back());
  // A fixed longer approach is honoured.
  fb::ShapingOptions slow = o;
  slow.approach_s = 5.0;
  EXPECT_NEAR(fb::shape_trajectory(live, w, slow).waypoint_time.front(), 5.0, 1e-9);
}

TEST(Trajectory, RejectsBadInput) {
  const fb::ShapingOptions o = options(0.008);
  EXPECT_THROW(fb::shape_trajectory(JointVector::Zero(), {}, o), std::invalid_argument);
  std::vector<JointVector> w = random_path(4, 10);
  w[7][3] = std::nan("");
  try {
    fb::shape_trajectory(JointVector::Zero(), w, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("waypoint 7, joint J4"), std::string::npos) << e.what();
  }
  fb::ShapingOptions bad = o;
  bad.cycle_s = 0.03;
  EXPECT_THROW(fb::shape_trajectory(JointVector::Zero(), random_path(4, 3), bad),
               std::invalid_argument);
  fb::ShapingOptions nolimits;
  EXPECT_THROW(fb::shape_trajectory(JointVector::Zero(), random_path(4, 3), nolimits),
               std::invalid_argument);
}

TEST(Trajectory, TimeScalingSlowsTheSamePath) {
  const std::vector<JointVector> w = random_path(5, 50);
  const fb::JointTrajectory t = fb::shape_trajectory(w.front(), w, options(0.008));
  const fb::JointTrajectory s = fb::time_scale(t, 2.0);
  EXPECT_NEAR(s.duration_s(), 2.0 * t.duration_s(), 0.008);
  EXPECT_EQ(s.position.front(), t.position.front());
  EXPECT_EQ(s.position.back(), t.position.back());
  double vt = 0.0, vs = 0.0;
  for (const auto& v : t.velocity) vt = std::max(vt, v.cwiseAbs().maxCoeff());
  for (const auto& v : s.velocity) vs = std::max(vs, v.cwiseAbs().maxCoeff());
  EXPECT_NEAR(vs, 0.5 * vt, 0.02 * vt);
  // Sample 2k of the slowed stream is sample k of the original.
  for (std::size_t k = 0; k < t.size(); k += 7) {
    EXPECT_LT((s.position[2 * k] - t.position[k]).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_THROW(fb::time_scale(t, 0.5), std::invalid_argument);
}
