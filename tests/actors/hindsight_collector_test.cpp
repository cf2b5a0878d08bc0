// Collector with hindsight relabelling: how many copies, which flags, and
// that each copy's goal is a pose the episode actually reached later.
#include "freefloat/actors/collector.hpp"

#include "freefloat/envs/observation.hpp"
#include "freefloat/envs/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace freefloat::actors {
namespace {

struct Copy {
  std::vector<float> obs, next_obs;
  float reward = 0.0f, discount = 0.0f;
};

struct HindsightSink final : TransitionSink {
  int obs_dim = 0;
  int real = 0;
  std::vector<Copy> copies;
  std::vector<std::vector<float>> real_next_obs;
  void add(const actors::NStepTransition& t) override {
    if (!t.relabelled) {
      ++real;
      real_next_obs.emplace_back(t.next_obs, t.next_obs + obs_dim);
      return;
    }
    copies.push_back(
        {{t.obs, t.obs + obs_dim}, {t.next_obs, t.next_obs + obs_dim}, t.reward, t.discount});
  }
};

void swing(const envs::RowMatrixXf& obs, envs::RowMatrixXf& actions) {
  for (Eigen::Index i = 0; i < actions.rows(); ++i)
    for (Eigen::Index k = 0; k < actions.cols(); ++k)
      actions(i, k) = 0.5f * std::sin(static_cast<float>(k) + obs(i, 0) * 3.0f + 0.3f);
}

TEST(CollectorHindsight, EveryStepGetsKCopiesWithReachedGoals) {
  envs::ScenarioConfig scenario = envs::load_scenario("reach");
  scenario.episode_steps = 12;
  CollectorOptions options;
  options.envs = 2;
  options.seed = 5;
  options.noise_sigma = 0.0;
  options.hindsight_goals = 3;
  Collector collector(scenario, options);
  HindsightSink sink;
  sink.obs_dim = collector.observation_size();
  for (int k = 0; k < 12; ++k) collector.step(swing, sink);

  const envs::ObservationLayout layout = envs::make_observation_layout(6, false);
  const int ee = layout.index("ee_x"), target = layout.index("target_x"), d = layout.index("d");
  EXPECT_EQ(sink.real, 2 * 12);
  ASSERT_EQ(sink.copies.size(), 2u * 12u * 3u);
  EXPECT_EQ(collector.relabelled_transitions(), 2 * 12 * 3);
  EXPECT_EQ(collector.env_steps(), 2 * 12);  // copies are not env steps
  int reached_at_this_step = 0;
  for (const Copy& c : sink.copies) {
    // The goal is the EE position of one of the episode's real next states.
    bool found = false;
    for (const auto& n : sink.real_next_obs) {
      if (std::abs(n[ee] - c.obs[target]) < 1e-6f &&
          std::abs(n[ee + 1] - c.obs[target + 1]) < 1e-6f &&
          std::abs(n[ee + 2] - c.obs[target + 2]) < 1e-6f)
        found = true;
    }
    EXPECT_TRUE(found);
    EXPECT_EQ(c.obs[target], c.next_obs[target]);  // one goal for both ends
    EXPECT_FLOAT_EQ(c.discount, 0.99f);            // truncation bootstraps
    const float next_d =
        std::hypot(c.next_obs[target] - c.next_obs[ee], c.next_obs[target + 1] - c.next_obs[ee + 1],
                   c.next_obs[target + 2] - c.next_obs[ee + 2]);
    EXPECT_NEAR(c.next_obs[d], next_d, 1e-5);
    if (c.next_obs[d] < 1e-6f) {
      ++reached_at_this_step;
      // d = 0 and ϑ = 0: both bonuses of the reach reward (spec §4), and no
      // distance or attitude penalty.
      EXPECT_GT(c.reward, 1.0f + 2.0f - 0.6f);
    }
  }
  EXPECT_GT(reached_at_this_step, 0);  // the "future" draw includes the step itself
}

TEST(CollectorHindsight, RefusedForNoisyObservations) {
  envs::ScenarioConfig scenario = envs::load_scenario("reach");
  scenario.noise.kind = envs::NoiseKind::kGaussian;
  CollectorOptions options;
  options.hindsight_goals = 4;
  EXPECT_THROW(Collector(scenario, options), std::invalid_argument);
  options.hindsight_goals = 65;
  EXPECT_THROW(Collector(envs::load_scenario("reach"), options), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::actors
