#include "freefloat/actors/collector.hpp"

#include "freefloat/envs/scenario.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "featherweight_model.hpp"

namespace freefloat::actors {
namespace {

struct RecordingSink final : TransitionSink {
  explicit RecordingSink(const Collector& c)
      : obs_dim(c.observation_size()), act_dim(c.action_size()) {}
  std::vector<float> rewards, discounts, first_obs, first_action;
  std::vector<EpisodeSummary> episodes;
  int obs_dim = 0, act_dim = 0;
  void add(const actors::NStepTransition& t) override {
    rewards.push_back(t.reward);
    discounts.push_back(t.discount);
    if (first_obs.empty()) {
      first_obs.assign(t.obs, t.obs + obs_dim);
      first_action.assign(t.action, t.action + act_dim);
    }
  }
  void episode_end(const EpisodeSummary& s) override { episodes.push_back(s); }
};

envs::ScenarioConfig short_reach3() {
  auto scenario = envs::load_scenario("reach3");
  scenario.episode_steps = 10;
  return scenario;
}

void zero_policy(const envs::RowMatrixXf&, envs::RowMatrixXf& actions) { actions.setZero(); }

// The training curriculum's gate (envs::TrainingCurriculum): 3 envs of
// 10-step episodes, blocks of 6 episodes. A block passes at steps 20, 50 and
// 80; the episodes begun before a raise (steps 21-30, 51-60) are not judged.
TEST(Collector, ACurriculumRisesOnlyWhenABlockOfItsEpisodesPassesTheGate) {
  const auto staged = [](const std::string& d0) {
    auto s = short_reach3();
    envs::apply_scenario_overrides(
        s,
        "reward: {d0: " + d0 + "}\n" +
            "training_curriculum: {orientation_from: 0.2, step: 0.3, gate: 0.9, window: 6}",
        "t");
    return s;
  };
  CollectorOptions options;
  options.envs = 3;
  options.seed = 5;
  Collector always(staged("50"), options);  // every episode ends within d0
  RecordingSink sink(always);
  EXPECT_DOUBLE_EQ(always.curriculum_level(), 0.2);
  EXPECT_DOUBLE_EQ(always.pool().env(0).curriculum_level(), 0.2);
  const auto run_to = [&](int steps) {
    while (always.env_steps() < 3 * steps) always.step(zero_policy, sink);
  };
  run_to(19);
  EXPECT_DOUBLE_EQ(always.curriculum_level(), 0.2);
  run_to(20);
  EXPECT_DOUBLE_EQ(always.curriculum_level(), 0.5);
  run_to(49);
  EXPECT_DOUBLE_EQ(always.curriculum_level(), 0.5);
  run_to(50);
  EXPECT_NEAR(always.curriculum_level(), 0.8, 1e-12);
  run_to(200);
  EXPECT_DOUBLE_EQ(always.curriculum_level(), 1.0);
  EXPECT_EQ(always.curriculum_raises(), 3);
  EXPECT_DOUBLE_EQ(always.pool().env(2).curriculum_level(), 1.0);
  for (const auto& e : sink.episodes) EXPECT_TRUE(e.success);

  // Steps that do not add up to 1 exactly in floating point still end at 1, raised once each.
  auto tenths = short_reach3();
  envs::apply_scenario_overrides(
      tenths,
      "reward: {d0: 50}\ntraining_curriculum: {orientation_from: 0.2, step: 0.1, window: 3}", "t");
  Collector stepped(tenths, options);
  RecordingSink steps_sink(stepped);
  for (int i = 0; i < 400; ++i) stepped.step(zero_policy, steps_sink);
  EXPECT_EQ(stepped.curriculum_level(), 1.0);
  EXPECT_EQ(stepped.curriculum_raises(), 8);

  Collector never(staged("1e-9"), options);  // no episode succeeds
  RecordingSink none(never);
  for (int i = 0; i < 200; ++i) never.step(zero_policy, none);
  EXPECT_DOUBLE_EQ(never.curriculum_level(), 0.2);
  EXPECT_EQ(never.curriculum_raises(), 0);

  Collector plain(short_reach3(), options);  // no curriculum: level 1, never raised
  RecordingSink any(plain);
  for (int i = 0; i < 30; ++i) plain.step(zero_policy, any);
  EXPECT_DOUBLE_EQ(plain.curriculum_level(), 1.0);
  EXPECT_EQ(plain.curriculum_raises(), 0);
}

TEST(Collector, OneStepTransitionsAndEpisodeEndsAreCounted) {
  CollectorOptions options;
  options.envs = 3;
  options.seed = 5;
  Collector collector(short_reach3(), options);
  RecordingSink sink(collector);
  for (int i = 0; i < 25; ++i) collector.step(zero_policy, sink);
  EXPECT_EQ(collector.env_steps(), 75);
  EXPECT_EQ(sink.rewards.size(), 75u);  // n = 1: one transition per env step
  // 10-step episodes: 2 finished per env after 25 steps.
  EXPECT_EQ(collector.episodes(), 6);
  ASSERT_EQ(sink.episodes.size(), 6u);
  for (const auto& e : sink.episodes) EXPECT_EQ(e.length, 10);
  // Truncation is not termination: every discount is gamma (spec §6, bootstrap through truncation).
  for (float d : sink.discounts) EXPECT_FLOAT_EQ(d, 0.99f);
}

TEST(Collector, NoiseIsAddedClippedAndSeeded) {
  CollectorOptions options;
  options.envs = 2;
  options.seed = 9;
  options.noise_sigma = 5.0;  // large: most components clip at +-1
  Collector a(short_reach3(), options), b(short_reach3(), options);
  RecordingSink sa(a), sb(a);
  a.step(zero_policy, sa);
  b.step(zero_policy, sb);
  ASSERT_EQ(sa.first_action.size(), 3u);
  EXPECT_EQ(sa.first_action, sb.first_action);
  bool any_clipped = false;
  for (float x : sa.first_action) {
    EXPECT_LE(std::abs(x), 1.0f);
    any_clipped |= std::abs(x) == 1.0f;
  }
  EXPECT_TRUE(any_clipped);
  options.seed = 10;
  Collector c(short_reach3(), options);
  RecordingSink sc(c);
  c.step(zero_policy, sc);
  EXPECT_NE(sa.first_action, sc.first_action);
}

TEST(Collector, NoiseScaleSilencesAndShrinksJointsOnTheirOwn) {
  CollectorOptions options;
  options.envs = 2;
  options.seed = 9;
  options.noise_sigma = 0.3;
  Collector full(short_reach3(), options);
  options.noise_scale = {1.0, 0.0, 0.25};
  Collector scaled(short_reach3(), options);
  RecordingSink sf(full), ss(full);
  full.step(zero_policy, sf);
  scaled.step(zero_policy, ss);
  ASSERT_EQ(ss.first_action.size(), 3u);
  ASSERT_NE(sf.first_action[0], 0.0f);
  // Same noise stream, multiplied per joint (the zero policy adds nothing).
  EXPECT_FLOAT_EQ(ss.first_action[0], sf.first_action[0]);
  EXPECT_EQ(ss.first_action[1], 0.0f);
  EXPECT_FLOAT_EQ(ss.first_action[2], 0.25f * sf.first_action[2]);

  options.noise_scale = {1.0, 0.5};  // reach3 has 3 joints
  try {
    Collector wrong(short_reach3(), options);
    FAIL() << "a noise scale of the wrong length was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has 2 factors but the action has 3"), std::string::npos)
        << e.what();
  }
}

TEST(Collector, RandomWarmupIgnoresThePolicy) {
  CollectorOptions options;
  options.envs = 2;
  options.random_steps = 4;
  options.noise_sigma = 0.0;
  Collector collector(short_reach3(), options);
  RecordingSink sink(collector);
  int policy_calls = 0;
  const ActFunction counting = [&](const envs::RowMatrixXf&, envs::RowMatrixXf& a) {
    ++policy_calls;
    a.setZero();
  };
  collector.step(counting, sink);  // env steps 0-1: random
  collector.step(counting, sink);  // 2-3: random
  EXPECT_EQ(policy_calls, 0);
  EXPECT_NE(sink.first_action, std::vector<float>(3, 0.0f));
  collector.step(counting, sink);
  EXPECT_EQ(policy_calls, 1);
}

TEST(Collector, NStepSumsRewards) {
  CollectorOptions one, three;
  one.envs = three.envs = 1;
  one.noise_sigma = three.noise_sigma = 0.0;
  three.n_step = 3;
  Collector c1(short_reach3(), one), c3(short_reach3(), three);
  RecordingSink s1(c1), s3(c1);
  for (int i = 0; i < 10; ++i) {
    c1.step(zero_policy, s1);
    c3.step(zero_policy, s3);
  }
  ASSERT_EQ(s1.rewards.size(), 10u);
  ASSERT_EQ(s3.rewards.size(), 10u);  // the episode end flushes the pending ones
  const double g = 0.99;
  EXPECT_NEAR(s3.rewards[0], s1.rewards[0] + g * s1.rewards[1] + g * g * s1.rewards[2], 1e-4);
  EXPECT_NEAR(s3.discounts[0], g * g * g, 1e-6);
  EXPECT_NEAR(s3.rewards[9], s1.rewards[9], 1e-6);  // last step: a 1-step horizon
  EXPECT_NEAR(s3.discounts[9], g, 1e-6);
}

// Only env 1 drives the featherweight wrist at its limit: its episodes, and
// only its, end diverged (truncated within a few steps), are summarised as
// such and counted; the transitions keep bootstrapping (truncation).
TEST(Collector, DivergedEpisodesAreFlaggedInTheSummaryAndCounted) {
  const auto scenario = testing_support::featherweight_reach(
      std::filesystem::path(::testing::TempDir()) / "collector-feather");
  CollectorOptions options;
  options.envs = 3;
  options.seed = 4;
  options.noise_sigma = 0.0;
  Collector collector(scenario, options);
  RecordingSink sink(collector);
  const ActFunction spin_env1 = [](const envs::RowMatrixXf&, envs::RowMatrixXf& a) {
    a.setZero();
    a(1, 5) = 1.0f;
  };
  for (int i = 0; i < 20; ++i) collector.step(spin_env1, sink);
  ASSERT_GE(sink.episodes.size(), 2u);
  for (const auto& e : sink.episodes) {
    EXPECT_EQ(e.env, 1);
    EXPECT_TRUE(e.diverged);
    EXPECT_LT(e.length, 5);
    EXPECT_TRUE(std::isfinite(e.episode_return));
  }
  EXPECT_EQ(collector.episodes(), static_cast<std::int64_t>(sink.episodes.size()));
  EXPECT_EQ(collector.diverged_episodes(), collector.episodes());
  EXPECT_EQ(collector.diverged_episodes(), collector.pool().diverged_episodes());
  for (float d : sink.discounts) EXPECT_FLOAT_EQ(d, 0.99f);
}

TEST(Collector, EpisodesThatEndAtTheTimeLimitAreNotDiverged) {
  CollectorOptions options;
  options.envs = 2;
  Collector collector(short_reach3(), options);
  RecordingSink sink(collector);
  for (int i = 0; i < 10; ++i) collector.step(zero_policy, sink);
  ASSERT_EQ(sink.episodes.size(), 2u);
  for (const auto& e : sink.episodes) EXPECT_FALSE(e.diverged);
  EXPECT_EQ(collector.diverged_episodes(), 0);
}

// Every transition, copied.
struct FullSink final : TransitionSink {
  explicit FullSink(const Collector& c) : obs_dim(c.observation_size()), act_dim(c.action_size()) {}
  struct Copy {
    std::vector<float> obs, action, next_obs;
    float reward = 0, discount = 0;
    int env_steps = 0;
  };
  std::vector<Copy> transitions;
  int episodes = 0, obs_dim, act_dim;
  void add(const actors::NStepTransition& t) override {
    transitions.push_back({{t.obs, t.obs + obs_dim},
                           {t.action, t.action + act_dim},
                           {t.next_obs, t.next_obs + obs_dim},
                           t.reward,
                           t.discount,
                           t.env_steps});
  }
  void episode_end(const EpisodeSummary&) override { ++episodes; }
};

// Decision interval 4 on 10-step episodes: decisions on steps 0, 4, 8 of
// each episode (holds of 4, 4 and 2 steps), each held and damped by the
// rate feedback on every step; one transition per decision with the mean
// reward of its steps. Checked against an EnvPool of the same seed stepped
// by hand with the actions that rule gives.
TEST(Collector, AHeldDecisionIsDampedEveryStepAndMakesOneTransition) {
  const envs::ScenarioConfig scenario = short_reach3();
  CollectorOptions options;
  options.envs = 2;
  options.seed = 9;
  options.noise_sigma = 0.0;
  options.decision_interval = 4;
  options.held_rate_feedback = {0.5, 0.0, 2.0};
  Collector collector(scenario, options);
  FullSink sink(collector);
  int decisions_asked = 0;
  // Decision j of every env: a constant that differs from the last one.
  const auto policy = [&](const envs::RowMatrixXf&, envs::RowMatrixXf& actions) {
    const float u = 0.8f * (decisions_asked % 2 == 0 ? 1.0f : -1.0f);
    actions.setConstant(u);
    ++decisions_asked;
  };
  envs::EnvPool reference(scenario, envs::EnvPoolOptions{2, 1, options.seed});
  reference.reset();
  const int dq1 = reference.observation_layout().index("dq1");
  envs::RowMatrixXf applied(2, 3);
  std::vector<std::vector<double>> expected_rewards(2);
  for (int step = 0; step < 20; ++step) {  // two episodes
    collector.step(policy, sink);
    const int in_episode = step % 10;
    const int decision = (step / 10) * 3 + in_episode / 4;
    const float u = 0.8f * (decision % 2 == 0 ? 1.0f : -1.0f);
    const auto& obs = reference.observations();
    const double gains[3] = {0.5, 0.0, 2.0};
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < 3; ++k)
        applied(i, k) = std::clamp(u - static_cast<float>(gains[k]) * obs(i, dq1 + k), -1.0f, 1.0f);
    reference.step(applied);
    for (int i = 0; i < 2; ++i)
      expected_rewards[static_cast<std::size_t>(i)].push_back(reference.rewards()[i]);
  }
  EXPECT_EQ(collector.env_steps(), 40);  // env steps are control steps
  EXPECT_EQ(collector.episodes(), 4);
  EXPECT_EQ(sink.episodes, 4);
  EXPECT_EQ(decisions_asked, 6);            // envs in step: one call per decision step
  ASSERT_EQ(sink.transitions.size(), 12u);  // 2 envs x 2 episodes x 3 decisions
  // The collector hands transitions env by env at each hold's end.
  const int hold_start[3] = {0, 4, 8};
  const int hold_len[3] = {4, 4, 2};
  for (std::size_t t = 0; t < sink.transitions.size(); ++t) {
    const auto& tr = sink.transitions[t];
    const int env = static_cast<int>(t % 2);
    const int decision = static_cast<int>(t / 2);
    const int episode = decision / 3, hold = decision % 3;
    double mean = 0.0;
    for (int j = 0; j < hold_len[hold]; ++j)
      mean += expected_rewards[static_cast<std::size_t>(env)]
                              [static_cast<std::size_t>(episode * 10 + hold_start[hold] + j)];
    mean /= hold_len[hold];
    EXPECT_NEAR(tr.reward, mean, 1e-5 * (1 + std::abs(mean))) << "transition " << t;
    EXPECT_FLOAT_EQ(tr.discount, 0.99f) << "gamma per decision; truncation bootstraps";
    EXPECT_EQ(tr.env_steps, hold_len[hold]) << "the control steps the learner counts";
    const float u = 0.8f * (decision % 2 == 0 ? 1.0f : -1.0f);
    for (float a : tr.action) EXPECT_EQ(a, u) << "the stored action is the held decision";
  }
  // The rate feedback acted inside the holds: the joints did not follow
  // the undamped decision (their rates were reduced).
  EXPECT_NE(sink.transitions[0].next_obs[static_cast<std::size_t>(dq1)], 0.0f);
}

TEST(Collector, DecisionIntervalOptionsAreChecked) {
  CollectorOptions options;
  options.decision_interval = 0;
  EXPECT_THROW(Collector(short_reach3(), options), std::invalid_argument);
  options.decision_interval = 2;
  options.hindsight_goals = 2;
  EXPECT_THROW(Collector(short_reach3(), options), std::invalid_argument);
  options.hindsight_goals = 0;
  options.held_rate_feedback = {1.0, 1.0};  // reach3 has 3 joints
  EXPECT_THROW(Collector(short_reach3(), options), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::actors
