#include "freefloat/evaluator/trace.hpp"

#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/policy/random_policy.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace freefloat::evaluator {
namespace {

policy::Policy random_policy(const envs::ScenarioConfig& scenario, bool still = false) {
  const envs::Env probe(scenario);
  policy::RandomPolicyOptions options;
  options.observation_size = probe.observation_size();
  options.action_size = probe.action_size();
  options.hidden = {16};
  options.seed = 5;
  policy::PolicySnapshot snapshot = policy::make_random_snapshot(options);
  if (still) {
    for (auto& layer : snapshot.network.layers) {
      layer.weight.setZero();
      layer.bias.setZero();
    }
  }
  return policy::Policy(snapshot);
}

TEST(Trace, IsExactlyTheSuiteEpisode) {
  auto scenario = envs::load_scenario("obstacle");
  scenario.episode_steps = 60;  // a short episode keeps the test fast
  const auto policy = random_policy(scenario);
  SuiteOptions suite;
  suite.episodes = 2;
  suite.seed = 3;
  const EvalSummary s = evaluate(policy, scenario, suite);
  const EpisodeTrace t = trace_episode(policy, scenario, suite, 1);
  const EpisodeResult& r = s.results[1];
  EXPECT_EQ(t.result.seed, r.seed);
  EXPECT_EQ(t.result.episode_return, r.episode_return);
  EXPECT_EQ(t.result.min_d, r.min_d);
  EXPECT_EQ(t.result.final_theta, r.final_theta);
  EXPECT_EQ(t.result.joint_rate_sq, r.joint_rate_sq);
  ASSERT_EQ(t.samples(), 61);  // reset + 60 steps
  EXPECT_EQ(t.joints, 6);
  EXPECT_EQ(t.links, 6);
  EXPECT_EQ(t.time.front(), 0.0);
  EXPECT_NEAR(t.time.back(), 60 * 0.025, 1e-9);
  EXPECT_NEAR(t.control_dt, 0.025, 1e-12);
  EXPECT_EQ(t.d.back(), r.final_d);
  EXPECT_NEAR(t.joint_rate_sq_cum.back(), r.joint_rate_sq, 1e-9 * (1 + r.joint_rate_sq));
  double smallest = INFINITY;
  for (double d : t.d) smallest = std::min(smallest, d);
  EXPECT_NEAR(smallest, r.min_d, 1e-12);
  ASSERT_EQ(t.torque.size(), 61u * 6u);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(t.torque[static_cast<std::size_t>(j)], 0.0);  // at reset
  double largest = 0.0;
  for (int k = 1; k < t.samples(); ++k) {
    for (int j = 0; j < 6; ++j) {
      const double tau = t.torque[static_cast<std::size_t>(k * 6 + j)];
      EXPECT_LE(std::abs(tau), t.torque_limit[static_cast<std::size_t>(j)] + 1e-12);
      largest = std::max(largest, std::abs(tau));
    }
  }
  EXPECT_GT(largest, 0.1);  // a random policy does move the arm
  EXPECT_EQ(t.link_proximal.size(), 61u * 6u);
  // The EE is the distal end of the last link (spec §2.1).
  EXPECT_NEAR((t.link_distal.back() - t.ee.back().position).norm(), 0.0, 1e-9);
  EXPECT_TRUE(t.has_obstacle);
  EXPECT_NEAR(t.obstacle.x(), 1.5, 1e-12);  // spec §5 `obstacle`
  EXPECT_NEAR(t.d0, 0.20, 1e-12);
  // The arm's reaction moves the free-floating base (Fig. 5.27).
  EXPECT_GT((t.base.back().position - t.base.front().position).norm(), 1e-6);
}

TEST(Trace, StillArmHasZeroTorqueAndAStillBase) {
  auto scenario = envs::load_scenario("reach");
  scenario.episode_steps = 20;
  const auto policy = random_policy(scenario, /*still=*/true);
  SuiteOptions suite;
  suite.episodes = 1;
  const EpisodeTrace t = trace_episode(policy, scenario, suite, 0);
  for (double tau : t.torque) EXPECT_EQ(tau, 0.0);
  for (double r : t.joint_rate_sq) EXPECT_NEAR(r, 0.0, 1e-20);
  EXPECT_NEAR((t.base.back().position - t.base.front().position).norm(), 0.0, 1e-12);
  EXPECT_NEAR(t.theta.back() * 180.0 / 3.14159265358979323846, 90.0, 1e-3);
}

TEST(Trace, IndexOutsideTheSuiteIsRefused) {
  const auto scenario = envs::load_scenario("reach");
  const auto policy = random_policy(scenario);
  SuiteOptions suite;
  suite.episodes = 3;
  try {
    trace_episode(policy, scenario, suite, 3);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("outside the suite (0 .. 2)"));
  }
  EXPECT_THROW(trace_episode(policy, scenario, suite, -1), std::invalid_argument);
}

TEST(Trace, JsonHasPerJointSeriesAndLinkSegments) {
  auto scenario = envs::load_scenario("reach");
  scenario.episode_steps = 10;
  const auto policy = random_policy(scenario);
  SuiteOptions suite;
  suite.episodes = 1;
  const auto j = nlohmann::json::parse(to_json(trace_episode(policy, scenario, suite, 0)));
  ASSERT_EQ(j["torque"].size(), 6u);
  EXPECT_EQ(j["torque"][0].size(), 11u);
  EXPECT_EQ(j["time"].size(), 11u);
  EXPECT_EQ(j["link_segments"][0].size(), 6u * 6u);
  EXPECT_EQ(j["base_orientation"][0].size(), 4u);
  EXPECT_NEAR(j["theta0_deg"].get<double>(), 15.0, 1e-9);  // spec §4 reach row
  EXPECT_TRUE(j["result"].contains("target"));
  EXPECT_FALSE(j["has_obstacle"].get<bool>());
}

TEST(Evaluate, RecordsEachEpisodesStartTarget) {
  const auto scenario = envs::load_scenario("random-target");
  auto short_scenario = scenario;
  short_scenario.episode_steps = 5;
  const auto policy = random_policy(short_scenario);
  SuiteOptions suite;
  suite.episodes = 6;
  const EvalSummary s = evaluate(policy, short_scenario, suite);
  for (const auto& r : s.results) {
    // spec §5 random-target: x, z in [0.5, 1.5], y in [-0.5, 0.5].
    EXPECT_GE(r.target_position.x(), 0.5);
    EXPECT_LE(r.target_position.x(), 1.5);
    EXPECT_GE(r.target_position.y(), -0.5);
    EXPECT_LE(r.target_position.y(), 0.5);
    EXPECT_GE(r.target_position.z(), 0.5);
    EXPECT_LE(r.target_position.z(), 1.5);
    EXPECT_FALSE(r.has_obstacle);
  }
  EXPECT_NE(s.results[0].target_position.x(), s.results[1].target_position.x());
  const auto j = nlohmann::json::parse(to_json(s, true));
  EXPECT_EQ(j["per_episode"][2]["target"][0].get<double>(), s.results[2].target_position.x());
  EXPECT_FALSE(j["per_episode"][0].contains("obstacle"));
}

}  // namespace
}  // namespace freefloat::evaluator
