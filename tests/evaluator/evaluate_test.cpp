#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/evaluator/trace.hpp"

#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/policy/random_policy.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "../actors/featherweight_model.hpp"

namespace freefloat::evaluator {
namespace {

// A policy whose output is tanh(0) = 0 for every input: zero torques, so the
// arm stays at rest at home and every figure can be computed by hand.
policy::PolicySnapshot still_snapshot(int obs, int act) {
  policy::RandomPolicyOptions options;
  options.observation_size = obs;
  options.action_size = act;
  options.hidden = {8};
  options.normalizer = false;
  policy::PolicySnapshot snapshot = policy::make_random_snapshot(options);
  for (auto& layer : snapshot.network.layers) {
    layer.weight.setZero();
    layer.bias.setZero();
  }
  return snapshot;
}
policy::Policy still_policy(int obs, int act) { return policy::Policy(still_snapshot(obs, act)); }

// Zero torques on every joint but the last, which it drives at +1 (tanh(20)):
// on the featherweight wrist every episode diverges within a few steps.
policy::PolicySnapshot spinning_wrist_snapshot(int obs, int act) {
  policy::PolicySnapshot snapshot = still_snapshot(obs, act);
  snapshot.network.layers.back().bias[act - 1] = 20.0f;
  return snapshot;
}

TEST(Evaluate, DivergedEpisodesAreFlaggedCountedAndReported) {
  const auto scenario = testing_support::featherweight_reach(
      std::filesystem::path(::testing::TempDir()) / "evaluate-feather");
  const envs::Env probe(scenario);
  const policy::Policy spinning(
      spinning_wrist_snapshot(probe.observation_size(), probe.action_size()));
  SuiteOptions suite;
  suite.episodes = 3;
  const EvalSummary s = evaluate(spinning, scenario, suite);
  EXPECT_EQ(s.diverged_episodes, 3);
  ASSERT_EQ(s.results.size(), 3u);
  for (const auto& r : s.results) {
    EXPECT_TRUE(r.diverged);
    EXPECT_LT(r.steps, 5);  // cut short, not the 400-step limit
    EXPECT_TRUE(std::isfinite(r.episode_return));
  }
  EXPECT_EQ(s.success_rate, 0.0);
  const auto j = nlohmann::json::parse(to_json(s, true));
  EXPECT_EQ(j.at("diverged_episodes").get<int>(), 3);
  EXPECT_TRUE(j.at("per_episode").at(0).at("diverged").get<bool>());
  EXPECT_THAT(to_text(s), ::testing::HasSubstr("diverged            3 of 3 episodes"));

  // The same model at rest never diverges: the count is the physics', not the model's.
  const EvalSummary still =
      evaluate(still_policy(probe.observation_size(), probe.action_size()), scenario, suite);
  EXPECT_EQ(still.diverged_episodes, 0);
  for (const auto& r : still.results) EXPECT_FALSE(r.diverged);
  EXPECT_EQ(nlohmann::json::parse(to_json(still)).at("diverged_episodes").get<int>(), 0);
  EXPECT_THAT(to_text(still), ::testing::HasSubstr("diverged            0 of 3 episodes"));
}

// Runs `freefloat evaluate ARGS`; returns the exit status and output.
int run_evaluate_cli(const std::string& args, std::string& out) {
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " evaluate " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) return -1;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe)) out += buf;
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// `freefloat evaluate --json` keeps the contract keys and adds diverged_episodes.
TEST(EvaluateCli, JsonCountsDivergedEpisodes) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "evaluate-cli-feather";
  const auto scenario = testing_support::featherweight_reach(dir);
  const envs::Env probe(scenario);
  const std::string policy_path = (dir / "spin.pb").string();
  policy::save_snapshot(spinning_wrist_snapshot(probe.observation_size(), probe.action_size()),
                        policy_path);
  std::string out;
  ASSERT_EQ(run_evaluate_cli("--policy " + policy_path + " --scenario reach --set model=" +
                                 scenario.model + " --set physics=fast --episodes 2 --json",
                             out),
            0)
      << out;
  const auto j = nlohmann::json::parse(out);
  for (const char* key : {"episodes", "success_rate", "capture_avoid_rate", "min_d_mean",
                          "min_theta_deg_mean", "diverged_episodes"}) {
    EXPECT_TRUE(j.contains(key)) << key << " in " << out;
  }
  EXPECT_EQ(j.at("episodes").get<int>(), 2);
  EXPECT_EQ(j.at("diverged_episodes").get<int>(), 2);
}

// --config scores on the run's scenario_overrides (here a 10 m capture
// radius that a still arm meets), not on the bare scenario of the snapshot.
TEST(EvaluateCli, ConfigAppliesTheRunsScenarioOverrides) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "evaluate-cli-config";
  std::filesystem::create_directories(dir);
  const envs::Env probe(envs::load_scenario("reach3"));
  const std::string policy_path = (dir / "still.pb").string();
  policy::PolicySnapshot still = still_snapshot(probe.observation_size(), probe.action_size());
  still.metadata.scenario_name = "reach3";
  policy::save_snapshot(still, policy_path);
  const std::string config_path = (dir / "config.yaml").string();
  {
    std::FILE* f = std::fopen(config_path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("scenario: reach3\nscenario_overrides: {reward: {d0: 10.0}}\n", f);
    std::fclose(f);
  }
  const std::string common = "--policy " + policy_path + " --episodes 2 --json";
  std::string bare, with_config, both;
  ASSERT_EQ(run_evaluate_cli(common, bare), 0) << bare;
  ASSERT_EQ(run_evaluate_cli(common + " --config " + config_path, with_config), 0) << with_config;
  EXPECT_EQ(nlohmann::json::parse(bare).at("success_rate").get<double>(), 0.0);
  EXPECT_EQ(nlohmann::json::parse(with_config).at("success_rate").get<double>(), 1.0);
  EXPECT_NE(run_evaluate_cli(common + " --config " + config_path + " --scenario reach", both), 0);
  EXPECT_THAT(both, ::testing::HasSubstr("excludes"));
}

TEST(Evaluate, StillArmOnReachGivesHandComputedErrors) {
  const auto scenario = envs::load_scenario("reach");
  const envs::Env probe(scenario);
  const auto policy = still_policy(probe.observation_size(), probe.action_size());
  SuiteOptions suite;
  suite.episodes = 2;
  const EvalSummary s = evaluate(policy, scenario, suite);
  // Home EE at (0, 0, 2.725) (spec §2.1), target at (1, 0, 1) (spec §5 `reach`).
  const double d_home = std::sqrt(1.0 + 1.725 * 1.725);
  EXPECT_EQ(s.episodes, 2);
  EXPECT_EQ(s.success_rate, 0.0);
  EXPECT_EQ(s.capture_avoid_rate, 0.0);
  EXPECT_NEAR(s.min_d_mean, d_home, 1e-6);
  EXPECT_NEAR(s.final_d_mean, d_home, 1e-6);
  // EE at identity, target (0.707, 0, 0.707, 0): a 90 degree rotation.
  EXPECT_NEAR(s.min_theta_deg_mean, 90.0, 1e-3);
  EXPECT_NEAR(s.joint_rate_sq_mean, 0.0, 1e-12);
  EXPECT_EQ(s.time_to_capture_mean, -1.0);
  ASSERT_EQ(s.results.size(), 2u);
  EXPECT_EQ(s.results[0].steps, scenario.episode_steps);
}

TEST(Evaluate, GenerousThresholdCountsCaptureFromTheFirstStep) {
  auto scenario = envs::load_scenario("reach3");
  envs::apply_scenario_overrides(scenario, "reward:\n  d0: 10.0\n", "test");
  const envs::Env probe(scenario);
  const auto policy = still_policy(probe.observation_size(), probe.action_size());
  SuiteOptions suite;
  suite.episodes = 3;
  const EvalSummary s = evaluate(policy, scenario, suite);
  EXPECT_EQ(s.success_rate, 1.0);
  EXPECT_EQ(s.capture_avoid_rate, 1.0);
  EXPECT_NEAR(s.time_to_capture_mean, 0.025, 1e-9);  // one control step (spec §3)
}

TEST(Evaluate, SameSuiteSameResultsAndJsonHasTheContractKeys) {
  const auto scenario = envs::load_scenario("random-target");
  const envs::Env probe(scenario);
  policy::RandomPolicyOptions options;
  options.observation_size = probe.observation_size();
  options.action_size = probe.action_size();
  options.hidden = {16, 16};
  const policy::Policy policy(policy::make_random_snapshot(options));
  SuiteOptions suite;
  suite.episodes = 3;
  suite.seed = 11;
  const EvalSummary a = evaluate(policy, scenario, suite);
  const EvalSummary b = evaluate(policy, scenario, suite);
  ASSERT_EQ(a.results.size(), 3u);
  for (std::size_t i = 0; i < a.results.size(); ++i) {
    EXPECT_EQ(a.results[i].min_d, b.results[i].min_d);
    EXPECT_EQ(a.results[i].episode_return, b.results[i].episode_return);
  }
  // Different episodes of a suite start differently (random targets).
  EXPECT_NE(a.results[0].final_d, a.results[1].final_d);
  const auto j = nlohmann::json::parse(to_json(a, true));
  for (const char* key :
       {"episodes", "success_rate", "capture_avoid_rate", "min_d_mean", "min_theta_deg_mean"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["per_episode"].size(), 3u);
}

TEST(Evaluate, TrainingStartsNeverReachTheEvaluationSuite) {
  // With along = [1, 1] every training reset starts on the target, so a still
  // arm would "succeed"; the suite and the trace must start from home as spec §5 says.
  const auto plain = envs::load_scenario("random-target");
  auto assisted = plain;
  envs::apply_scenario_overrides(assisted, "training_starts: {toward_target: 1, along: [1, 1]}",
                                 "test");
  envs::Env trained_on(assisted);
  trained_on.reset(1);  // a seed whose target the arm can take (training starts need one)
  ASSERT_FALSE(trained_on.arm_state().q.isZero());  // the actors' env does start elsewhere
  const envs::Env probe(plain);
  const auto policy = still_policy(probe.observation_size(), probe.action_size());
  SuiteOptions suite;
  suite.episodes = 3;
  const EvalSummary a = evaluate(policy, plain, suite);
  const EvalSummary b = evaluate(policy, assisted, suite);
  EXPECT_EQ(b.success_rate, 0.0);
  ASSERT_EQ(a.results.size(), b.results.size());
  for (std::size_t i = 0; i < a.results.size(); ++i) {
    EXPECT_EQ(a.results[i].min_d, b.results[i].min_d);
    EXPECT_EQ(a.results[i].final_d, b.results[i].final_d);
  }
  const EpisodeTrace t = trace_episode(policy, assisted, suite, 1);
  ASSERT_FALSE(t.ee.empty());
  EXPECT_NEAR(t.ee.front().position.z(), 2.725, 1e-6);  // home EE (spec §2.1)
}

TEST(Evaluate, PolicyThatDoesNotFitIsRefused) {
  const auto scenario = envs::load_scenario("reach");
  const auto policy = still_policy(5, 6);
  try {
    evaluate(policy, scenario, SuiteOptions{});
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("takes 5 observations"));
  }
}

}  // namespace
}  // namespace freefloat::evaluator
