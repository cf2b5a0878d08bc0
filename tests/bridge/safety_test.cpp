#include "freefloat/bridge/safety.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/trajectory.hpp"
#include "freefloat/common/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

namespace fb = freefloat::bridge;
using fb::JointVector;

namespace {

const fb::JointLimits& robot_limits() {
  static const fb::JointLimits l =
      fb::load_robot_model(std::string(FREEFLOAT_SOURCE_DIR) + "/configs/testbed/m20id25.yaml")
          .limits;
  return l;
}

// The test's own reading of what the controller sees, written apart from
// the library: positions inside the limits and backward differences from
// rest at `live`, into a hold after the end, within the (margin-reduced)
// limits. Returns "" if fine.
std::string independent_check(const fb::JointTrajectory& t, const JointVector& live,
                              const fb::JointLimits& l) {
  std::vector<JointVector> q;
  q.push_back(live);
  q.push_back(live);
  q.push_back(live);
  q.push_back(live);
  for (const JointVector& p : t.position) q.push_back(p);
  for (int i = 0; i < 3; ++i) q.push_back(t.position.back());
  const double dt = t.cycle_s;
  for (std::size_t k = 3; k < q.size(); ++k) {
    for (int j = 0; j < 6; ++j) {
      const double x = q[k][j];
      if (!(x >= l.lower[j] && x <= l.upper[j])) return "position at " + std::to_string(k);
      const double v = (q[k][j] - q[k - 1][j]) / dt;
      const double v1 = (q[k - 1][j] - q[k - 2][j]) / dt;
      const double v2 = (q[k - 2][j] - q[k - 3][j]) / dt;
      const double a = (v - v1) / dt, a1 = (v1 - v2) / dt;
      const double jk = (a - a1) / dt;
      if (std::abs(v) > l.max_velocity[j] * (1 + 1e-9)) return "velocity at " + std::to_string(k);
      if (std::abs(a) > l.max_acceleration[j] * (1 + 1e-9))
        return "acceleration at " + std::to_string(k);
      if (std::abs(jk) > l.max_jerk[j] * (1 + 1e-9)) return "jerk at " + std::to_string(k);
    }
  }
  return "";
}

fb::ShapingOptions shaping(double cycle) {
  fb::ShapingOptions o;
  o.cycle_s = cycle;
  o.approach_limits = robot_limits();
  return o;
}

// Raw (unshaped) samples with analytic rates from finite differences.
fb::JointTrajectory raw(const std::vector<JointVector>& q, double dt) {
  fb::JointTrajectory t;
  t.cycle_s = dt;
  t.position = q;
  t.velocity.assign(q.size(), JointVector::Zero());
  t.acceleration.assign(q.size(), JointVector::Zero());
  for (std::size_t k = 1; k + 1 < q.size(); ++k) {
    t.velocity[k] = (q[k + 1] - q[k - 1]) / (2 * dt);
    t.acceleration[k] = (q[k + 1] - 2 * q[k] + q[k - 1]) / (dt * dt);
  }
  return t;
}

}  // namespace

TEST(Safety, LimitsCarryAtLeastFivePercentMargin) {
  EXPECT_THROW(fb::safety_limits(robot_limits(), 0.01), std::invalid_argument);
  EXPECT_THROW(fb::safety_limits(robot_limits(), 1.0), std::invalid_argument);
  const fb::SafetyLimits s = fb::safety_limits(robot_limits(), 0.05, 0.01);
  EXPECT_NEAR(s.limits.max_velocity[0], 0.95 * robot_limits().max_velocity[0], 1e-12);
  EXPECT_NEAR(s.limits.max_jerk[5], 0.95 * robot_limits().max_jerk[5], 1e-9);
  EXPECT_NEAR(s.limits.upper[1], robot_limits().upper[1] - 0.01, 1e-12);
  fb::JointLimits bad = robot_limits();
  bad.max_acceleration[2] = 0.0;
  EXPECT_THROW(fb::safety_limits(bad), std::invalid_argument);
}

TEST(Safety, ShapedSlowPathPassesUnchanged) {
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  std::vector<JointVector> w;
  for (int i = 0; i < 100; ++i) w.push_back(JointVector::Constant(0.2 * std::sin(i * 0.01)));
  const fb::JointTrajectory t = fb::shape_trajectory(JointVector::Zero(), w, shaping(0.008));
  const fb::SafeTrajectory s = fb::enforce_limits(t, JointVector::Zero(), lim);
  EXPECT_EQ(s.time_scale, 1.0);
  EXPECT_EQ(s.trajectory.size(), t.size());
  EXPECT_LE(s.peak_velocity_ratio, 1.0);
  EXPECT_EQ(independent_check(s.trajectory, JointVector::Zero(), lim.limits), "");
}

TEST(Safety, FastPathIsSlowedIntoTheLimits) {
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  // J1 on q = A (1 - cos wt) over one period, peaking at 2x its speed limit.
  std::vector<JointVector> w;
  const int steps = 31;  // one period = 31 waypoint steps
  const double om = 2 * std::numbers::pi / (steps * 0.025),
               A = 2.0 * robot_limits().max_velocity[0] / om;
  for (int i = 0; i <= steps; ++i) {
    JointVector q = JointVector::Zero();
    q[0] = A * (1.0 - std::cos(om * i * 0.025));
    w.push_back(q);
  }
  const JointVector live = w.front();
  const fb::JointTrajectory t = fb::shape_trajectory(live, w, shaping(0.008));
  EXPECT_GT(fb::measure(t, live, lim).peak_velocity_ratio, 1.5);
  const fb::SafeTrajectory s = fb::enforce_limits(t, live, lim);
  EXPECT_GT(s.time_scale, 1.5);
  EXPECT_LT(s.time_scale, 10.0);
  EXPECT_EQ(independent_check(s.trajectory, live, lim.limits), "");
  EXPECT_LT((s.trajectory.position.back() - w.back()).norm(), 0.01);
  fb::SafetyOptions refuse;
  refuse.allow_time_scaling = false;
  try {
    fb::enforce_limits(t, live, lim, refuse);
    FAIL();
  } catch (const fb::SafetyError& e) {
    EXPECT_NE(std::string(e.what()).find("J1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("exceeds the limit"), std::string::npos) << e.what();
  }
}

TEST(Safety, RefusesNanJumpsStartsAwayFromLiveAndOutOfRange) {
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  std::vector<JointVector> q(50, JointVector::Zero());
  // NaN
  auto nan = q;
  nan[20][2] = std::nan("");
  EXPECT_THROW(fb::enforce_limits(raw(nan, 0.008), JointVector::Zero(), lim), fb::SafetyError);
  // A 50 mm-class jump (0.5 rad on J1) in one cycle: no slowing of up to 10x can absorb it.
  auto jump = q;
  for (std::size_t k = 25; k < jump.size(); ++k) jump[k][0] = 0.5;
  EXPECT_THROW(fb::enforce_limits(raw(jump, 0.008), JointVector::Zero(), lim), fb::SafetyError);
  // Starting away from the live position.
  try {
    fb::enforce_limits(raw(q, 0.008), JointVector::Constant(0.01), lim);
    FAIL();
  } catch (const fb::SafetyError& e) {
    EXPECT_NE(std::string(e.what()).find("live position"), std::string::npos) << e.what();
  }
  // Beyond a joint's range.
  auto range = q;
  for (std::size_t k = 0; k < range.size(); ++k) range[k][4] = 0.0;
  range.back()[4] = robot_limits().upper[4] + 0.001;
  try {
    fb::enforce_limits(raw(range, 0.008), JointVector::Zero(), lim);
    FAIL();
  } catch (const fb::SafetyError& e) {
    EXPECT_NE(std::string(e.what()).find("J5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside its range"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fb::enforce_limits(fb::JointTrajectory{}, JointVector::Zero(), lim),
               fb::SafetyError);
}

TEST(Safety, PropertyNothingEmittedExceedsAnyLimit) {
  // Random and adversarial inputs: smooth paths at random speeds, random
  // steps, NaN, huge jumps, paths pinned at the range edge, noise. Every
  // outcome is either a SafetyError or a trajectory that the independent
  // check accepts.
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  freefloat::common::Rng rng(99);
  int accepted = 0, refused = 0, slowed = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const int kind = trial % 6;
    const double cycle = trial % 2 == 0 ? 0.008 : 0.004;
    std::vector<JointVector> w;
    JointVector c, amp, phase;
    const double om = rng.uniform(0.5, 6.0);  // rad/s
    for (int j = 0; j < 6; ++j) {
      amp[j] = rng.uniform(0.0, 0.3);
      phase[j] = rng.uniform(0.0, 6.0);
      c[j] = rng.uniform(-0.3, 0.3);
      // At the edge: the path's top lies 0.001 rad inside the upper limit.
      if (kind == 4) c[j] = lim.limits.upper[j] - amp[j] - 1e-3;
    }
    const double step = rng.uniform(0.05, 0.5), noise = rng.uniform(1e-3, 0.1);
    for (int i = 0; i < 40; ++i) {
      JointVector q;
      for (int j = 0; j < 6; ++j) q[j] = c[j] + amp[j] * std::sin(om * 0.025 * i + phase[j]);
      if (kind == 1 && i >= 20) q[1] += step;  // step
      if (kind == 2) {
        for (int j = 0; j < 6; ++j) q[j] += noise * rng.uniform(-1.0, 1.0);  // noise
      }
      if (kind == 3 && i >= 10) q[1] += 100.0;        // huge jump
      if (kind == 5 && i == 33) q[4] = std::nan("");  // NaN
      w.push_back(q);
    }
    const JointVector live = w.front();
    try {
      fb::JointTrajectory t;
      if ((trial / 6) % 3 == 0) {
        t = raw(w, cycle);  // unshaped: straight to the safety layer
      } else {
        t = fb::shape_trajectory(live, w, shaping(cycle));
      }
      const fb::SafeTrajectory s = fb::enforce_limits(t, live, lim);
      ASSERT_EQ(independent_check(s.trajectory, live, lim.limits), "")
          << "trial " << trial << " kind " << kind;
      ++accepted;
      if (s.time_scale > 1.0) ++slowed;
    } catch (const fb::SafetyError& e) {
      if (std::getenv("FREEFLOAT_TEST_VERBOSE"))
        std::printf("trial %d kind %d: %s\n", trial, kind, e.what());
      ++refused;
    } catch (const std::invalid_argument&) {
      ++refused;  // the shaper refuses NaN before the safety layer sees it
    }
  }
  EXPECT_GT(accepted, 20);
  EXPECT_GT(refused, 20);
  EXPECT_GT(slowed, 5);
}

TEST(Safety, CommandGuardChecksEveryCommand) {
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  std::vector<JointVector> w;
  for (int i = 0; i < 80; ++i) w.push_back(JointVector::Constant(0.3 * std::sin(i * 0.03)));
  const JointVector live = JointVector::Constant(-0.1);
  const fb::SafeTrajectory s =
      fb::enforce_limits(fb::shape_trajectory(live, w, shaping(0.008)), live, lim);
  fb::CommandGuard guard(lim, 0.008, live);
  for (std::size_t k = 0; k < s.trajectory.size() / 2; ++k)
    ASSERT_NO_THROW(guard.check(s.trajectory.position[k]));
  const JointVector last = guard.last();
  // A jump is refused and leaves the guard where it was.
  JointVector jump = s.trajectory.position[s.trajectory.size() / 2];
  jump[2] += 0.05;
  std::string why;
  EXPECT_FALSE(guard.would_pass(jump, &why));
  EXPECT_NE(why.find("J3"), std::string::npos) << why;
  EXPECT_THROW(guard.check(jump), fb::SafetyError);
  EXPECT_EQ(guard.last(), last);
  JointVector nan = jump;
  nan[0] = std::nan("");
  EXPECT_THROW(guard.check(nan), fb::SafetyError);
  JointVector out = s.trajectory.position[s.trajectory.size() / 2];
  out[0] = lim.limits.upper[0] + 0.1;
  EXPECT_THROW(guard.check(out), fb::SafetyError);
  for (std::size_t k = s.trajectory.size() / 2; k < s.trajectory.size(); ++k) {
    ASSERT_NO_THROW(guard.check(s.trajectory.position[k])) << "sample " << k;
  }
  EXPECT_THROW(fb::CommandGuard(lim, 0.0, live), std::invalid_argument);
}

// closing-s3: the trained policy's 190-step prefix was refused because the
// stop after its last waypoint ran J2 from 149.3 deg at 65 deg/s past 160 deg.
// Synthetic version: J2 (and J1, far from its ends) arrive at the last
// waypoint moving; J2 is `room` inside a range end, less than the gentle
// stop needs. The stop must brake J2 inside the range (J1 keeps its gentle
// stop), every command the guard would send stays in every limit, and the
// stream ends at rest; with too little room the plan is refused, naming J2,
// the time and the values, and nothing exists to send.
TEST(Safety, StopNearARangeEndBrakesInsideTheRangeOrIsRefused) {
  const fb::SafetyLimits lim = fb::safety_limits(robot_limits());
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double speed = 0.5;  // rad/s (28.6 deg/s) on J2 at the last waypoint
  // The 40-waypoint path: J1 at 0.3 rad/s from 0, J2 at +-speed toward the
  // chosen range end, which it ends `room` short of.
  const auto path = [&](bool upper, double room) {
    const double end = upper ? lim.limits.upper[1] - room : lim.limits.lower[1] + room;
    const double dir = upper ? 1.0 : -1.0;
    std::vector<JointVector> w;
    for (int i = 0; i < 40; ++i) {
      JointVector q(0.3 * 0.025 * i, end - dir * speed * 0.025 * (39 - i), 0.0, 0.0, -0.5, 0.0);
      w.push_back(q);
    }
    return w;
  };
  fb::JointLimits wide = robot_limits();
  wide.upper[1] = 180 * kDeg;
  wide.lower[1] = -120 * kDeg;
  for (const bool upper : {true, false}) {
    SCOPED_TRACE(upper ? "toward the upper limit" : "toward the lower limit");
    const std::vector<JointVector> w = path(upper, 3.5 * kDeg);
    const JointVector live = w.front();
    const double edge = upper ? lim.limits.upper[1] : lim.limits.lower[1];
    // Without the range end in view (a wider range) the gentle stop runs
    // past it: the case this test is about.
    fb::ShapingOptions o_wide = shaping(0.008);
    o_wide.approach_limits = wide;
    const fb::JointTrajectory naive = fb::shape_trajectory(live, w, o_wide);
    const double naive_end = naive.position.back()[1];
    EXPECT_TRUE(upper ? naive_end > edge : naive_end < edge) << naive_end / kDeg << " deg";

    const fb::JointTrajectory t = fb::shape_trajectory(live, w, shaping(0.008));
    const fb::SafeTrajectory s = fb::enforce_limits(t, live, lim);
    EXPECT_EQ(s.time_scale, 1.0);  // the harder brake stays within the limits as planned
    EXPECT_EQ(independent_check(s.trajectory, live, lim.limits), "");
    // Every command as the stream client sends it, then the hold at the end.
    fb::CommandGuard guard(lim, 0.008, live);
    for (std::size_t k = 0; k < s.trajectory.size(); ++k) {
      ASSERT_NO_THROW(guard.check(s.trajectory.position[k])) << "sample " << k;
      const double q2 = s.trajectory.position[k][1];
      ASSERT_TRUE(q2 >= lim.limits.lower[1] && q2 <= lim.limits.upper[1])
          << "sample " << k << ": J2 at " << q2 / kDeg << " deg";
    }
    for (int k = 0; k < 3; ++k) ASSERT_NO_THROW(guard.check(s.trajectory.position.back()));
    // At rest at the end, inside the range and short of the edge by < 1 deg
    // (it braked just hard enough); J1 kept its gentle stop.
    const std::size_t m = s.trajectory.size();
    EXPECT_EQ(s.trajectory.velocity.back(), JointVector::Zero());
    EXPECT_LT((s.trajectory.position[m - 1] - s.trajectory.position[m - 2]).cwiseAbs().maxCoeff(),
              1e-5);  // the last cycle of a quintic stop: ~ v dt^3 / T^2
    const double gap = std::abs(edge - s.trajectory.position.back()[1]);
    EXPECT_GT(gap, 0.0);
    EXPECT_LT(gap, 1.0 * kDeg);
    EXPECT_NEAR(s.trajectory.position.back()[0], naive.position.back()[0], 1e-12);
    EXPECT_LT(t.duration_s(), naive.duration_s() + 1e-9);

    // Too little room for any stop within the limits: refused, naming why
    // (the time: the last waypoint's, the same approach as above).
    char at[64];
    std::snprintf(at, sizeof at, "t = %.3f s", t.waypoint_time.back());
    const std::vector<JointVector> tight = path(upper, 0.3 * kDeg);
    try {
      fb::shape_trajectory(tight.front(), tight, shaping(0.008));
      FAIL() << "a stop that cannot end inside the range was planned";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("trajectory: refused: J2 cannot come to rest inside its range"),
                std::string::npos)
          << msg;
      EXPECT_NE(msg.find(at), std::string::npos) << at << " in " << msg;
      EXPECT_NE(msg.find(upper ? "moving at 28.648 deg/s toward its upper limit 160.000 deg"
                               : "moving at -28.648 deg/s toward its lower limit -100.000 deg"),
                std::string::npos)
          << msg;
      EXPECT_NE(msg.find("0.300 deg away"), std::string::npos) << msg;
    }
    // The same path streamed 8x slower (as the mission does when the safety
    // layer must slow it anyway): a stop planned for the slowed rates fits.
    fb::ShapingOptions slowed = shaping(0.008);
    slowed.stop_time_scale = 8.0;
    const fb::JointTrajectory ts =
        fb::time_scale(fb::shape_trajectory(tight.front(), tight, slowed), 8.0);
    const fb::SafeTrajectory ss = fb::enforce_limits(ts, tight.front(), lim);
    EXPECT_EQ(independent_check(ss.trajectory, tight.front(), lim.limits), "");
    EXPECT_LT(ss.trajectory.velocity.back().cwiseAbs().maxCoeff(), 1e-12);
  }
  // A range that is not set cannot be planned in.
  fb::ShapingOptions no_range = shaping(0.008);
  no_range.approach_limits.upper[3] = no_range.approach_limits.lower[3];
  EXPECT_THROW(fb::shape_trajectory(JointVector::Zero(), path(true, 0.1), no_range),
               std::invalid_argument);
}
