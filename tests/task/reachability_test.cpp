// Kinematic reachability (freefloat/envs/reachability.hpp, `freefloat
// reachability`) and the training starts that share its solver
// (ScenarioConfig::training_starts).
#include "freefloat/envs/reachability.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "task_test_util.hpp"

namespace freefloat::envs {
namespace {

using test_support::kDeg;

using test_support::with;

ReachabilityReport run(const ScenarioConfig& s, int samples, std::uint64_t seed, int starts = 32) {
  ReachabilityOptions o;
  o.samples = samples;
  o.seed = seed;
  o.random_starts = starts;
  return reachability(s, o);
}

// The task's own collision measures (ScenarioSampler::in_collision), re-checked here.
bool collision_free(const ScenarioConfig& s, const ModelDescription& model, const JointVector& q,
                    bool has_obstacle, const Eigen::Vector3d& obstacle) {
  std::vector<double> radii;
  for (const auto& l : model.links) radii.push_back(l.radius);
  ArmState arm;
  forward_kinematics(model, Pose{}, q, arm);
  const RewardConfig& r = s.reward;
  if (min_self_distance(r.self_measure, arm, radii.data()) < r.d_l) return false;
  if (min_base_clearance(arm, radii.data(), model.base.size) < r.base_margin) return false;
  return !has_obstacle || min_obstacle_distance(r.obstacle_measure, arm, radii.data(), obstacle,
                                                s.obstacle_radius) >= r.d_ob;
}

TEST(Reachability, EpisodesAreThoseOfTheEvaluationSuite) {
  for (const std::string name : {"random-target-orientation", "random-all"}) {
    SCOPED_TRACE(name);
    ScenarioConfig s = load_scenario(name);
    // Training starts do not change what is drawn, and evaluation clears them anyway.
    apply_scenario_overrides(s, "training_starts: {toward_target: 1}", "test");
    const ReachabilityReport r = run(s, 4, 17, 2);
    Env env(evaluation_scenario(s));
    ASSERT_EQ(r.episodes.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      const EpisodeReachability& e = r.episodes[static_cast<std::size_t>(i)];
      EXPECT_EQ(e.env_seed, common::derive_seed(17, static_cast<std::uint64_t>(i)));
      env.reset(e.env_seed);
      const InitialConditions& ic = env.initial_conditions();
      EXPECT_EQ(e.target.position, ic.target.position);
      EXPECT_EQ(e.target.orientation.coeffs(), ic.target.orientation.coeffs());
      EXPECT_EQ(e.has_obstacle, ic.has_obstacle);
      EXPECT_EQ(e.obstacle, ic.obstacle);
    }
  }
}

TEST(Reachability, ReachOnFfsm6TakesThePoseItself) {
  const ReachabilityReport r = run(load_scenario("reach"), 2, 1);
  EXPECT_EQ(r.model, "ffsm6");
  EXPECT_DOUBLE_EQ(r.reachable_fraction, 1.0);
  for (const auto& e : r.episodes) {
    EXPECT_TRUE(e.reachable);
    EXPECT_TRUE(e.collision_free);
    EXPECT_LT(e.d, 0.05);
    EXPECT_LT(e.theta, 1.0 * kDeg);
  }
  EXPECT_LT(r.worst_best_theta, 1.0 * kDeg);
}

// The roll wrist locks the tool axis to link 5 (spec §2.1 amendment): the
// §5.3 pose itself is ~20° out of reach. With d0 = 0.15 m of slack the best
// is ~13.5° at the very edge of d0 (and only with link 2 folded back over
// link 1, which the task's measures allow).
TEST(Reachability, RollWristCannotTakeTheReachPose) {
  const ScenarioConfig roll = with("reach", "model: ffsm6-roll-wrist");
  const ReachabilityReport tight =
      run(with("reach", "model: ffsm6-roll-wrist\nreward: {d0: 0.05}"), 1, 1);
  EXPECT_DOUBLE_EQ(tight.reachable_fraction, 0.0);
  EXPECT_GT(tight.worst_best_theta, 15.0 * kDeg);
  EXPECT_LT(tight.worst_best_theta, 25.0 * kDeg);
  EXPECT_LT(tight.episodes[0].d, 0.05);
  const ReachabilityReport exact =
      run(with("reach", "model: ffsm6-roll-wrist\nreward: {d0: 0.005}"), 1, 1);
  EXPECT_GT(exact.worst_best_theta, 20.0 * kDeg);
  const ReachabilityReport spec = run(roll, 1, 1);
  EXPECT_GT(spec.episodes[0].theta, 12.0 * kDeg);
  EXPECT_GT(spec.episodes[0].d, 0.14);  // the whole slack of d0 is used
  // The pitching wrist takes the same pose within the tight d0.
  const ReachabilityReport pitch = run(with("reach", "reward: {d0: 0.05}"), 1, 1);
  EXPECT_DOUBLE_EQ(pitch.reachable_fraction, 1.0);
  EXPECT_LT(pitch.worst_best_theta, 1.0 * kDeg);
}

// An independent, derivative-free search (random restarts, each a hill climb
// with Gaussian steps on ϑ + penalties, exact measures) finds nothing better
// than the solver's ϑ with d < d0.
TEST(Reachability, ARandomHillClimbDoesNotBeatTheSolver) {
  const ScenarioConfig s = with("reach", "model: ffsm6-roll-wrist");
  const ModelDescription model = scenario_model(s);
  const ReachabilityReport r = run(s, 1, 1);
  const Pose target = r.episodes[0].target;
  common::Rng rng(99);
  ArmState arm;
  const auto cost = [&](const JointVector& q, double& d, double& theta) {
    forward_kinematics(model, Pose{}, q, arm);
    d = (target.position - arm.ee.position).norm();
    theta = orientation_error(target.orientation, arm.ee.orientation);
    const bool ok = collision_free(s, model, q, false, Eigen::Vector3d::Zero());
    return theta + 10.0 * std::max(0.0, d - s.reward.d0) + (ok ? 0.0 : 10.0);
  };
  double best = 10.0;
  for (int restart = 0; restart < 150; ++restart) {
    JointVector q(6);
    for (int j = 0; j < 6; ++j) q[j] = rng.uniform(-M_PI, M_PI);
    double d = 0.0;
    double theta = 0.0;
    double c = cost(q, d, theta);
    double sigma = 0.5;
    for (int it = 0; it < 4000 && sigma > 1e-5; ++it) {
      JointVector t = q;
      for (int j = 0; j < 6; ++j) t[j] += sigma * rng.normal();
      double d2 = 0.0;
      double theta2 = 0.0;
      const double c2 = cost(t, d2, theta2);
      if (c2 < c) {
        q = t;
        c = c2;
        d = d2;
        theta = theta2;
        sigma *= 1.5;
      } else {
        sigma *= 0.97;
      }
    }
    if (d < s.reward.d0 && collision_free(s, model, q, false, Eigen::Vector3d::Zero()))
      best = std::min(best, theta);
  }
  EXPECT_LT(best, 10.0);  // the climb found poses within d0 at all
  EXPECT_GE(best, r.episodes[0].theta - 0.05 * kDeg)
      << "hill climb " << best / kDeg << " deg, solver " << r.episodes[0].theta / kDeg;
}

TEST(Reachability, RandomTargetOnFfsm6NearlyAllReachableRollWristNot) {
  const ReachabilityReport pitch = run(load_scenario("random-target"), 40, 1);
  // Measured: 39 of 40 (and 98 of 100, docs/scenarios.md); the ones out of
  // reach are corners with |y| near 0.5 m.
  EXPECT_GE(pitch.reachable_fraction, 0.95);
  EXPECT_LT(pitch.median_best_theta, 5.0 * kDeg);
  const ReachabilityReport roll = run(with("random-target", "model: ffsm6-roll-wrist"), 40, 1);
  EXPECT_LT(roll.reachable_fraction, 0.9);
  EXPECT_GT(roll.worst_best_theta, 30.0 * kDeg);
  for (std::size_t i = 0; i < pitch.episodes.size(); ++i) {
    EXPECT_EQ(pitch.episodes[i].target.position, roll.episodes[i].target.position);
  }
}

// Every reported pose is what forward kinematics gives, collision-free by the
// task's measures (obstacle included), with q wrapped into (-pi, pi].
TEST(Reachability, ReportedPosesAreCollisionFreeAndMatchTheirErrors) {
  const ScenarioConfig s = load_scenario("random-joints-obstacle");
  const ModelDescription model = scenario_model(s);
  const ReachabilityReport r = run(s, 8, 3, 8);
  ArmState arm;
  int reachable = 0;
  for (const auto& e : r.episodes) {
    ASSERT_EQ(e.q.size(), 6);
    for (int j = 0; j < 6; ++j) {
      EXPECT_GT(e.q[j], -M_PI);
      EXPECT_LE(e.q[j], M_PI);
    }
    forward_kinematics(model, Pose{}, e.q, arm);
    EXPECT_NEAR((arm.ee.position - e.target.position).norm(), e.d, 1e-12);
    EXPECT_NEAR(orientation_error(e.target.orientation, arm.ee.orientation), e.theta, 1e-12);
    EXPECT_TRUE(e.has_obstacle);
    EXPECT_EQ(e.collision_free, collision_free(s, model, e.q, true, e.obstacle));
    EXPECT_EQ(e.reachable, e.collision_free && e.d < s.reward.d0 && e.theta < s.reward.theta0);
    reachable += e.reachable ? 1 : 0;
  }
  EXPECT_DOUBLE_EQ(r.reachable_fraction, reachable / 8.0);
}

TEST(Reachability, ThreeDofCasesJudgePositionOnly) {
  const ReachabilityReport r = run(load_scenario("reach3"), 1, 1);
  EXPECT_FALSE(r.success_needs_orientation);
  EXPECT_DOUBLE_EQ(r.reachable_fraction, 1.0);
  EXPECT_LT(r.episodes[0].d, 1e-6);  // the target itself, not just within d0
}

TEST(Reachability, BadInputsAreClearErrors) {
  const auto message_of = [](auto&& f) {
    try {
      f();
      return std::string("no error");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
  };
  const ScenarioConfig reach = load_scenario("reach");
  EXPECT_NE(message_of([&] { run(reach, 0, 1); }).find("samples"), std::string::npos);
  EXPECT_NE(message_of([&] { run(reach, 1, 1, -1); }).find("random_starts"), std::string::npos);
  ScenarioConfig mismatch = load_scenario("random-joints");
  mismatch.model = "ffsm3";
  const std::string m = message_of([&] { run(mismatch, 1, 1); });
  EXPECT_NE(m.find("joints"), std::string::npos) << m;
  EXPECT_NE(m.find("ffsm3"), std::string::npos) << m;
  ScenarioConfig unknown = load_scenario("reach");
  unknown.model = "no-such-arm";
  EXPECT_NE(message_of([&] { run(unknown, 1, 1); }).find("no-such-arm"), std::string::npos);
}

// Training starts: the target of every seed is the scenario's own draw, the
// start pose is collision-free, and with along = [1, 1] it is the IK solution
// itself, which meets the success rule.
TEST(TrainingStartsKeepTheTarget, TargetsAndObstaclesAreTheScenariosOwnForEverySeed) {
  for (const std::string name : {"random-target", "random-all", "random-joints-obstacle"}) {
    SCOPED_TRACE(name);
    const ScenarioConfig plain_s = load_scenario(name);
    const ModelDescription model = scenario_model(plain_s);
    ScenarioSampler plain(plain_s, model);
    ScenarioSampler assisted(with(name, "training_starts: {toward_target: 1, along: [0.3, 1]}"),
                             model);
    InitialConditions a;
    InitialConditions b;
    int moved = 0;
    for (std::uint64_t seed = 0; seed < 150; ++seed) {
      plain.draw(seed, a);
      assisted.draw(seed, b);
      ASSERT_EQ(a.target.position, b.target.position) << "seed " << seed;
      ASSERT_EQ(a.target.orientation.coeffs(), b.target.orientation.coeffs()) << "seed " << seed;
      ASSERT_EQ(a.obstacle, b.obstacle) << "seed " << seed;
      ASSERT_EQ(a.redraws, b.redraws) << "seed " << seed;
      EXPECT_TRUE(collision_free(plain_s, model, b.q, b.has_obstacle, b.obstacle))
          << "seed " << seed;
      moved += a.q != b.q ? 1 : 0;
    }
    EXPECT_GT(moved, 100) << "training starts used in only " << moved << " of 150 draws";
  }
}

TEST(TrainingStartsKeepTheTarget, AlongOneStartsOnASuccessPose) {
  for (const std::string name : {"random-target", "random-all"}) {
    SCOPED_TRACE(name);
    const ScenarioConfig s = with(name, "training_starts: {toward_target: 1, along: [1, 1]}");
    const ModelDescription model = scenario_model(s);
    ScenarioSampler plain(load_scenario(name), model);
    ScenarioSampler sampler(s, model);
    InitialConditions own;
    InitialConditions ic;
    ArmState arm;
    int on_target = 0;
    int exact = 0;
    for (std::uint64_t seed = 0; seed < 100; ++seed) {
      plain.draw(seed, own);
      sampler.draw(seed, ic);
      forward_kinematics(model, Pose{}, ic.q, arm);
      const double d = (arm.ee.position - ic.target.position).norm();
      const double theta = orientation_error(ic.target.orientation, arm.ee.orientation);
      EXPECT_TRUE(collision_free(s, model, ic.q, ic.has_obstacle, ic.obstacle));
      if (ic.q == own.q) continue;  // fell back to the scenario's own start
      EXPECT_LT(d, s.reward.d0) << "seed " << seed;
      EXPECT_LT(theta, s.reward.theta0) << "seed " << seed;
      ++on_target;
      exact += d < 0.01 && theta < 1.0 * kDeg ? 1 : 0;
    }
    // reachability: 98 of 100 random-target episodes can succeed at all.
    EXPECT_GE(on_target, 90) << on_target << " of 100 starts on a success pose";
    EXPECT_GT(exact, 0);
  }
}

TEST(TrainingStartsKeepTheTarget, OutOfReachTargetsKeepTheScenariosStart) {
  const std::string far = "target: {position: [3.5, 0, 1]}\n";
  const ScenarioConfig plain_s = with("random-joints", far);
  const ModelDescription model = scenario_model(plain_s);
  ScenarioSampler plain(plain_s, model);
  ScenarioSampler assisted(with("random-joints", far + "training_starts: {toward_target: 1}"),
                           model);
  InitialConditions a;
  InitialConditions b;
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    plain.draw(seed, a);
    assisted.draw(seed, b);
    EXPECT_EQ(a.q, b.q);
    EXPECT_EQ(a.target.position, b.target.position);
  }
}

// Runs the binary; stdout only (progress on stderr dropped) or both.
std::string run_command(const std::string& args, int& status, bool with_stderr = true) {
  const std::string command =
      std::string(FREEFLOAT_BINARY) + " " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  const int raw = pclose(pipe);
  status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128;
  return out;
}

TEST(ReachabilityCommand, JsonHasTheSummaryAndEveryEpisode) {
  int status = -1;
  const std::string out =
      run_command("reachability --scenario reach --samples 2 --seed 1 --json", status, false);
  ASSERT_EQ(status, 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  for (const char* key :
       {"samples", "reachable_fraction", "median_best_theta_deg", "worst_best_theta_deg",
        "scenario", "model", "seed", "base", "episodes"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["samples"], 2);
  EXPECT_EQ(j["base"], "fixed");
  EXPECT_EQ(j["scenario"], "reach");
  EXPECT_EQ(j["model"], "ffsm6");
  EXPECT_DOUBLE_EQ(j["reachable_fraction"].get<double>(), 1.0);
  ASSERT_EQ(j["episodes"].size(), 2u);
  for (const auto& e : j["episodes"]) {
    for (const char* key : {"d_m", "theta_deg", "reachable", "q_rad", "target"}) {
      EXPECT_TRUE(e.contains(key)) << key;
    }
    EXPECT_EQ(e["q_rad"].size(), 6u);
    EXPECT_EQ(e["target"]["position"].size(), 3u);
  }
}

TEST(ReachabilityCommand, ModelAndConfigSwitchWhatIsExamined) {
  int status = -1;
  const std::string roll = run_command(
      "reachability --scenario reach --model ffsm6-roll-wrist --samples 1 --json", status, false);
  ASSERT_EQ(status, 0) << roll;
  const nlohmann::json r = nlohmann::json::parse(roll);
  EXPECT_EQ(r["model"], "ffsm6-roll-wrist");
  EXPECT_GT(r["worst_best_theta_deg"].get<double>(), 12.0);
  // --config: the training config's scenario with its scenario_overrides.
  const std::string path = ::testing::TempDir() + "reachability_config.yaml";
  std::ofstream(path) << "scenario: reach\nscenario_overrides:\n  model: ffsm6-roll-wrist\n"
                         "  reward: {d0: 0.05}\n";
  const std::string cfg =
      run_command("reachability --config " + path + " --samples 1 --json", status, false);
  ASSERT_EQ(status, 0) << cfg;
  const nlohmann::json c = nlohmann::json::parse(cfg);
  EXPECT_EQ(c["model"], "ffsm6-roll-wrist");
  EXPECT_DOUBLE_EQ(c["d0_m"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(c["reachable_fraction"].get<double>(), 0.0);
  // The readable table ends with the summary.
  const std::string text = run_command("reachability --scenario reach --samples 1", status);
  ASSERT_EQ(status, 0) << text;
  EXPECT_NE(text.find("reachable fraction: 1.000"), std::string::npos) << text;
  EXPECT_NE(text.find("base held fixed"), std::string::npos) << text;
}

TEST(ReachabilityCommand, BadInputNamesWhatIsWrong) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"reachability --scenario no-such-scenario --samples 1", "no-such-scenario"},
      {"reachability --scenario reach --model no-such-arm --samples 1", "no-such-arm"},
      {"reachability --scenario reach --samples 0", "--samples"},
      {"reachability --scenario random-joints --model ffsm3 --samples 1", "joints"},
      {"reachability --samples 1", "--scenario"},
  };
  for (const auto& [args, expected] : cases) {
    int status = 0;
    const std::string out = run_command(args, status);
    EXPECT_NE(status, 0) << args << "\n" << out;
    EXPECT_NE(out.find(expected), std::string::npos) << args << "\n" << out;
    EXPECT_EQ(out.find("terminate called"), std::string::npos) << out;
  }
}

}  // namespace
}  // namespace freefloat::envs
