#include "freefloat/evaluator/evaluate.hpp"

#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/policy/random_policy.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace freefloat::evaluator {
namespace {

// A policy whose output is tanh(0) = 0 for every input: zero torques, so the
// arm stays at rest at home and every figure can be computed by hand.
policy::Policy still_policy(int obs, int act) {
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
  return policy::Policy(snapshot);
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
