#include "freefloat/bridge/mission.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/random_policy.hpp"

#include "bridge_test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace fb = freefloat::bridge;
namespace fp = freefloat::policy;
using fb::JointVector;

namespace {

using fb::testing::kin;
using fb::testing::testbed;

// A stand-in for a trained ffsm6 snapshot: a joint-space PD law written as
// the same MLP the snapshots hold (ReLU pairs carry ±u, the tanh output
// saturates like a trained actor): action_i = tanh(kp_i (goal_i - q_i) - kd_i dq_i).
// Observation layout (observation.hpp): q at 0..5, dq at 6..11 of 43. The
// roll joints J4 and J6 drive links of tiny axial inertia (0.0063 kg m²):
// their gains are small, or the 25 ms control step makes them chatter.
fp::Policy pd_policy(const Eigen::Matrix<double, 6, 1>& goal) {
  const float kp[6] = {1.0f, 1.0f, 1.0f, 0.05f, 0.5f, 0.02f};
  const float kd[6] = {2.0f, 2.0f, 2.0f, 0.1f, 1.0f, 0.05f};
  fp::NetworkWeights net;
  fp::DenseLayer l1, l2;
  l1.weight = Eigen::MatrixXf::Zero(12, 43);
  l1.bias = Eigen::VectorXf::Zero(12);
  l1.activation = fp::Activation::kRelu;
  l2.weight = Eigen::MatrixXf::Zero(6, 12);
  l2.bias = Eigen::VectorXf::Zero(6);
  l2.activation = fp::Activation::kTanh;
  for (int i = 0; i < 6; ++i) {
    for (int s = 0; s < 2; ++s) {
      const float sign = s == 0 ? 1.0f : -1.0f;
      l1.weight(i + 6 * s, i) = -kp[i] * sign;
      l1.weight(i + 6 * s, 6 + i) = -kd[i] * sign;
      l1.bias(i + 6 * s) = kp[i] * float(goal[i]) * sign;
      l2.weight(i, i + 6 * s) = sign;
    }
  }
  net.layers = {l1, l2};
  Eigen::VectorXf limits(6);
  limits << 6, 6, 6, 3, 3, 3;
  return fp::Policy(net, fp::NormalizerState{}, limits);
}

const fp::Policy& policy() {
  static const fp::Policy p =
      pd_policy((Eigen::Matrix<double, 6, 1>() << 0.14, 0.5, 1.0, 0.0, 0.9, 0.0).finished());
  return p;
}

const fb::TargetEstimate kSection76 = fb::parse_target_pose("1.0950,0.1510,0.6384,0,0,0");

// Limits and rates as the controller sees them (written apart from the library).
void expect_within_limits(const fb::JointTrajectory& t, const JointVector& live,
                          const fb::JointLimits& l) {
  std::vector<JointVector> q(4, live);
  q.insert(q.end(), t.position.begin(), t.position.end());
  for (int i = 0; i < 3; ++i) q.push_back(t.position.back());
  const double dt = t.cycle_s;
  for (std::size_t k = 3; k < q.size(); ++k) {
    for (int j = 0; j < 6; ++j) {
      ASSERT_GE(q[k][j], l.lower[j]);
      ASSERT_LE(q[k][j], l.upper[j]);
      const double v = (q[k][j] - q[k - 1][j]) / dt, v1 = (q[k - 1][j] - q[k - 2][j]) / dt,
                   v2 = (q[k - 2][j] - q[k - 3][j]) / dt;
      const double a = (v - v1) / dt, a1 = (v1 - v2) / dt;
      ASSERT_LE(std::abs(v), l.max_velocity[j] * (1 + 1e-9)) << "sample " << k << " J" << j + 1;
      ASSERT_LE(std::abs(a), l.max_acceleration[j] * (1 + 1e-9)) << "sample " << k << " J" << j + 1;
      ASSERT_LE(std::abs((a - a1) / dt), l.max_jerk[j] * (1 + 1e-9))
          << "sample " << k << " J" << j + 1;
    }
  }
}

// FK of the streamed joints against the simulated path mapped through
// equivalence: exact (IK tolerance) at the waypoints, and within the stated
// interpolation tolerance at every controller sample of the path.
constexpr double kSamplePositionTol = 0.005;    // m
constexpr double kSampleOrientationTol = 0.01;  // rad
void expect_reproduces_path(const fb::RobotPlan& p) {
  for (std::size_t i = 0; i < p.waypoints.size(); ++i) {
    const Eigen::Isometry3d T = kin().forward(p.waypoints[i]);
    ASSERT_LT(fb::position_error(T, p.waypoint_flange[i]), 1e-6) << "waypoint " << i;
    ASSERT_LT(fb::orientation_error(T, p.waypoint_flange[i]), 1e-6) << "waypoint " << i;
  }
  double worst_p = 0.0, worst_o = 0.0;
  const std::size_t end = p.trajectory.waypoint_sample.back();
  for (std::size_t k = p.path_start_sample; k <= end; ++k) {
    const Eigen::Isometry3d T = kin().forward(p.trajectory.position[k]);
    worst_p = std::max(worst_p, fb::position_error(T, p.expected_flange[k]));
    worst_o = std::max(worst_o, fb::orientation_error(T, p.expected_flange[k]));
  }
  EXPECT_LT(worst_p, kSamplePositionTol);
  EXPECT_LT(worst_o, kSampleOrientationTol);
}

TEST(Mission, APlannedMissionThatWouldEnterAKeepOutBoxIsRefusedBeforeStreaming) {
  fb::MissionOptions opt;
  opt.max_steps = 40;
  fb::TestbedConfig t = testbed();
  const fb::MissionPlan plan =
      fb::plan_mission(policy(), kSection76, t, kin(), kin(), t.home_A, t.home_B, opt);
  EXPECT_GT(plan.workspace.samples, 0u);
  EXPECT_GE(plan.workspace.min_separation_m, t.min_separation_m);
  // Robot B's flange at its first sample, boxed in.
  const fb::RobotPoints pb =
      fb::robot_points(kin(), t.T_B, t.tool_B, plan.robot_b.trajectory.position.front());
  t.keep_out.push_back({"mock-up stand", pb.at[2].array() - 0.02, pb.at[2].array() + 0.02});
  try {
    fb::plan_mission(policy(), kSection76, t, kin(), kin(), t.home_A, t.home_B, opt);
    ADD_FAILURE() << "a plan through a keep-out box was accepted";
  } catch (const fb::MissionError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("workspace: robot B's flange"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("'mock-up stand'"));
  }
}

}  // namespace

TEST(Mission, ParsesTargetPoses) {
  EXPECT_NEAR(kSection76.position.x(), 1.095, 1e-12);
  EXPECT_NEAR(kSection76.position.z(), 0.6384, 1e-12);
  EXPECT_EQ(kSection76.rpy, Eigen::Vector3d::Zero());
  EXPECT_THROW(fb::parse_target_pose("1,2,3"), std::invalid_argument);
  EXPECT_THROW(fb::parse_target_pose("1,2,3,4,5,x"), std::invalid_argument);
  EXPECT_THROW(fb::parse_target_pose("1,2,3,4,5,nan"), std::invalid_argument);
  EXPECT_THROW(fb::parse_target_pose("1,2,3,4,5,6,7"), std::invalid_argument);
}

TEST(Mission, Section76PlanIsWithinLimitsAndReproducesTheSimulatedPaths) {
  fb::MissionOptions opt;
  const fb::MissionPlan plan = fb::plan_mission(policy(), kSection76, testbed(), kin(), kin(),
                                                testbed().home_A, testbed().home_B, opt);
  const fb::SimulatedMission& sim = plan.simulation;
  ASSERT_EQ(sim.ee.size(), 401u);  // reset + 400 control steps (spec §3)
  // The target tumbles at the §7.4 rates from the estimate.
  EXPECT_LT((sim.target.front().translation() - kSection76.position).norm(), 1e-9);
  EXPECT_NEAR(sim.target.back().translation().x() - sim.target.front().translation().x(),
              -0.01 * 10.0, 1e-9);
  const double rate = Eigen::Vector3d(0.28, 2.8, 0.28).norm() * std::numbers::pi / 180.0;
  EXPECT_NEAR(fb::orientation_error(sim.target.front(), sim.target.back()), rate * 10.0, 1e-9);

  // Equivalence mapping of the recorded paths.
  for (std::size_t k = 0; k < sim.ee.size(); k += 50) {
    EXPECT_LT((plan.robot_a.waypoint_flange[k].matrix() -
               fb::robot_a_flange(testbed(), opt.mode, sim.ee[k], sim.base[k]).matrix())
                  .norm(),
              1e-12);
    EXPECT_LT((plan.robot_b.waypoint_flange[k].matrix() -
               fb::robot_b_flange(testbed(), opt.mode, sim.target[k], sim.base[k]).matrix())
                  .norm(),
              1e-12);
  }
  const fb::SafetyLimits lim = fb::safety_limits(kin().model().limits, opt.safety_margin);
  for (const fb::RobotPlan* p : {&plan.robot_a, &plan.robot_b}) {
    EXPECT_EQ(p->trajectory.position.front(), p->start);
    EXPECT_NEAR(p->trajectory.cycle_s, 0.008, 1e-15);
    expect_within_limits(p->trajectory, p->start, lim.limits);
    expect_reproduces_path(*p);
  }
  // In step: the same approach and time scale, so the path starts on the same sample.
  EXPECT_EQ(plan.robot_a.time_scale, plan.robot_b.time_scale);
  EXPECT_EQ(plan.robot_a.path_start_sample, plan.robot_b.path_start_sample);
}

// Robot B plays the disturbance model's motion in place of the constant
// tumble: displacement and rotation since the motion's first sample.
TEST(Mission, ADisturbanceMotionReplacesTheConstantTumble) {
  fb::MissionOptions opt;
  std::vector<fb::MotionSample> motion;
  for (int i = 0; i <= 100; ++i) {  // 10 s from t = 3 s: 0.05 m along y, 20° about body z
    fb::MotionSample s;
    s.t = 3.0 + 0.1 * i;
    s.position = Eigen::Vector3d(0.2, 0.005 * 0.1 * i, 0.7);
    s.orientation = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.2 * std::numbers::pi / 180.0 * i, Eigen::Vector3d::UnitZ()));
    motion.push_back(s);
  }
  opt.tumble.motion = motion;
  opt.max_steps = 200;  // 5 s
  const fb::MissionPlan plan = fb::plan_mission(policy(), kSection76, testbed(), kin(), kin(),
                                                testbed().home_A, testbed().home_B, opt);
  const fb::SimulatedMission& sim = plan.simulation;
  ASSERT_EQ(sim.target.size(), 201u);
  EXPECT_LT((sim.target.front().translation() - kSection76.position).norm(), 1e-9);
  const Eigen::Vector3d moved = sim.target.back().translation() - sim.target.front().translation();
  EXPECT_LT((moved - Eigen::Vector3d(0.0, 0.025, 0.0)).norm(), 1e-9);  // 5 s of the 10 s
  // 5 s of 2°/s about the target's own z axis.
  const Eigen::Matrix3d turn = sim.target.front().linear().transpose() * sim.target.back().linear();
  const Eigen::AngleAxisd aa(turn);
  EXPECT_NEAR(aa.angle(), 10.0 * std::numbers::pi / 180.0, 1e-9);
  EXPECT_NEAR(std::abs(aa.axis().z()), 1.0, 1e-9);
  const fb::SafetyLimits lim = fb::safety_limits(kin().model().limits, opt.safety_margin);
  expect_within_limits(plan.robot_b.trajectory, plan.robot_b.start, lim.limits);
  expect_reproduces_path(plan.robot_b);
}

TEST(Mission, Mode2AndFourMillisecondCycles) {
  fb::MissionOptions opt;
  opt.mode = fb::EquivalenceMode::kBaseRelative;
  opt.shaping.cycle_s = 0.004;
  opt.max_steps = 200;
  const fb::MissionPlan plan = fb::plan_mission(policy(), kSection76, testbed(), kin(), kin(),
                                                testbed().home_A, testbed().home_B, opt);
  ASSERT_EQ(plan.simulation.ee.size(), 201u);
  EXPECT_NEAR(plan.robot_a.trajectory.cycle_s, 0.004, 1e-15);
  // Mode 2 follows the EE relative to the moving base: it differs from mode 1
  // once the base has moved.
  const auto& s = plan.simulation;
  const Eigen::Isometry3d mode1 =
      fb::robot_a_flange(testbed(), fb::EquivalenceMode::kInertial, s.ee.back(), s.base.back());
  EXPECT_GT(fb::position_error(mode1, plan.robot_a.waypoint_flange.back()) +
                fb::orientation_error(mode1, plan.robot_a.waypoint_flange.back()),
            1e-6);
  const fb::SafetyLimits lim = fb::safety_limits(kin().model().limits, opt.safety_margin);
  expect_within_limits(plan.robot_a.trajectory, plan.robot_a.start, lim.limits);
  expect_within_limits(plan.robot_b.trajectory, plan.robot_b.start, lim.limits);
  expect_reproduces_path(plan.robot_a);
  expect_reproduces_path(plan.robot_b);
}

TEST(Mission, Mode2OutOfReachIsRefusedEarlyNamingTheFirstStepAndPose) {
  // Mode 2 over the whole episode: relative to the recoiling base the EE path
  // runs further than in mode 1 and leaves robot A's reach near its end.
  fb::MissionOptions opt;
  opt.mode = fb::EquivalenceMode::kBaseRelative;
  try {
    (void)fb::plan_mission(policy(), kSection76, testbed(), kin(), kin(), testbed().home_A,
                           testbed().home_B, opt);
    ADD_FAILURE() << "mode 2 over 10 s was planned with the shipped testbed file";
  } catch (const fb::MissionError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("robot A: the simulated path leaves the robot's reach at simulation step"),
              std::string::npos)
        << w;
    EXPECT_NE(w.find("flange pose ("), std::string::npos) << w;
    EXPECT_NE(w.find("roll/pitch/yaw ("), std::string::npos) << w;
    EXPECT_NE(w.find("robot_a_from_spacecraft"), std::string::npos) << w;
    EXPECT_NE(w.find("Nothing was sent"), std::string::npos) << w;
    std::cout << w << "\n";
  }
}

// A policy trained with the learning features (docs/observation.md) reads a
// longer observation: the mission builds it when told, and refuses otherwise.
TEST(Mission, PolicyWithLearningFeaturesGetsItsObservation) {
  fb::MissionOptions opt;
  opt.max_steps = 10;
  fp::RandomPolicyOptions ro;
  ro.observation_size = 43 + 2 * 6 + 3;
  ro.action_size = 6;
  ro.hidden = {8};
  const fp::Policy rich(fp::make_random_snapshot(ro));
  EXPECT_THROW(fb::simulate_mission(rich, kSection76, testbed(), opt), fb::MissionError);
  opt.observation = {.joint_sincos = true, .orientation_error = true};
  const fb::SimulatedMission sim = fb::simulate_mission(rich, kSection76, testbed(), opt);
  EXPECT_EQ(sim.ee.size(), 11u);
}

TEST(Mission, ClearErrors) {
  fb::MissionOptions opt;
  opt.max_steps = 20;
  // A policy for another scenario size.
  fp::RandomPolicyOptions ro;
  ro.observation_size = 37;
  ro.action_size = 3;
  ro.hidden = {8};
  const fp::Policy wrong(fp::make_random_snapshot(ro));
  try {
    fb::plan_mission(wrong, kSection76, testbed(), kin(), kin(), testbed().home_A, testbed().home_B,
                     opt);
    FAIL();
  } catch (const fb::MissionError& e) {
    EXPECT_NE(std::string(e.what()).find("37 observations"), std::string::npos) << e.what();
  }
  // A target the robot B cannot reach from where the testbed puts it.
  try {
    fb::plan_mission(policy(), fb::parse_target_pose("6,0,0.6,0,0,0"), testbed(), kin(), kin(),
                     testbed().home_A, testbed().home_B, opt);
    FAIL();
  } catch (const fb::MissionError& e) {
    EXPECT_NE(std::string(e.what()).find("robot B: the simulated path leaves the robot's reach "
                                         "at simulation step 0"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("3.8 m from its base origin"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("robot_b_base"), std::string::npos) << e.what();
  }
  opt.scenario = "no-such-scenario";
  EXPECT_THROW(fb::simulate_mission(policy(), kSection76, testbed(), opt), fb::MissionError);
}

// closing-s3's trained 190-step prefix, synthetic: robot A's flange path is
// FK of a joint path on which J1 makes a quick bump (peak 1.2x its speed
// limit, several times its acceleration: the safety layer slows the plan ~4x)
// while J2 closes on its 160 deg limit at 65 deg/s, 8 deg short at the last
// step. At full speed no stop fits in 8 deg (refused, naming J2); the mission
// plans the stop for the slowing the path needs anyway, and then every
// sample stays inside the range and the stream ends at rest.
TEST(Mission, AStopNearARangeEndIsPlannedForTheSlowedPath) {
  // A joint-space construction near J2's range end, whose wrist dips below
  // the testbed's floor box: the workspace check is not what is tested here.
  fb::TestbedConfig tb = testbed();
  tb.keep_out.clear();
  constexpr double kDeg = std::numbers::pi / 180.0;
  const auto simulated = [&](bool bump) {
    fb::SimulatedMission sim;
    const int steps = 16;  // 0.4 s
    const double om = 2.0 * std::numbers::pi / (steps * 0.025);
    const Eigen::Isometry3d target = tb.T_B * kin().forward(tb.home_B) * tb.tool_B;
    for (int k = 0; k <= steps; ++k) {
      JointVector q = tb.home_A;
      q[0] = -20 * kDeg + (bump ? 5 * kDeg * (1.0 - std::cos(om * 0.025 * k)) : 0.0);
      q[1] = (152 - 65 * 0.025 * (steps - k)) * kDeg;
      sim.ee.push_back(tb.T_A * kin().forward(q) * tb.tool_A);
      sim.base.push_back(Eigen::Isometry3d::Identity());
      sim.target.push_back(target);
    }
    return sim;
  };
  const auto start = [&] {
    JointVector q = tb.home_A;
    q[0] = -20 * kDeg;
    q[1] = (152 - 65 * 0.025 * 16) * kDeg;
    return q;
  }();
  const fb::MissionOptions opt;
  const fb::JointLimits safe = fb::safety_limits(kin().model().limits, opt.safety_margin).limits;

  const fb::MissionPlan plan =
      fb::plan_mission(simulated(true), tb, kin(), kin(), start, tb.home_B, opt);
  const fb::RobotPlan& a = plan.robot_a;
  EXPECT_GT(a.time_scale, 1.3);
  EXPECT_LE(a.time_scale, opt.safety.max_time_scale);
  EXPECT_EQ(a.time_scale, plan.robot_b.time_scale);  // the robots stay in step
  expect_within_limits(a.trajectory, start, safe);
  double top = -1e9;
  for (const JointVector& q : a.trajectory.position) top = std::max(top, q[1]);
  EXPECT_LE(top, kin().model().limits.upper[1]);
  EXPECT_GT(top, 152 * kDeg);  // it passed the last waypoint, then braked
  EXPECT_LT(a.trajectory.velocity.back().cwiseAbs().maxCoeff(), 1e-12);
  expect_reproduces_path(a);

  // The same J2 approach with nothing that needs slowing: refused.
  try {
    (void)fb::plan_mission(simulated(false), tb, kin(), kin(), start, tb.home_B, opt);
    FAIL() << "a stop that cannot end inside J2's range was planned";
  } catch (const fb::MissionError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("robot A: trajectory: refused: J2 cannot come to rest inside its range"),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find("toward its upper limit 160.000 deg"), std::string::npos) << msg;
  }
}
