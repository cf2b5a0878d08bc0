// hindsight_goals in the training config: parsed, range-checked, carried in
// the resolved YAML the learner hands to actors, and usable end to end.
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/common/config.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

namespace freefloat::training {
namespace {

TEST(HindsightConfig, ParsedRangeCheckedAndRoundTripped) {
  const TrainConfig c = parse_train_config(
      "scenario: reach\nhindsight_goals: 4\nscenario_overrides:\n"
      "  observation: {joint_sincos: true, orientation_error: true}\n",
      "test.yaml");
  EXPECT_EQ(c.collector.hindsight_goals, 4);
  EXPECT_TRUE(c.scenario.observation.joint_sincos);
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(again.collector.hindsight_goals, 4);
  EXPECT_TRUE(again.scenario.observation.orientation_error);
  EXPECT_EQ(config_hash(again), config_hash(c));
  EXPECT_NE(config_hash(parse_train_config("scenario: reach\n", "plain")), config_hash(c));
  EXPECT_THROW(parse_train_config("scenario: reach\nhindsight_goals: 65\n", "bad.yaml"),
               common::ConfigError);
}

TEST(HindsightConfig, SingleProcessRunStoresCopiesButCountsEnvSteps) {
  TrainConfig c = parse_train_config(
      "scenario: reach\nhindsight_goals: 2\nenvs: 2\nmax_env_steps: 1600\nlearning_starts: 400\n"
      "random_steps: 0\nupdates_per_env_step: 0.25\nscenario_overrides: {episode_steps: 100}\n"
      "learner: {hidden: [16, 16], batch_size: 64, normalize_observations: true}\n"
      "evaluation: {every_env_steps: 0, episodes: 2}\n",
      "test.yaml");
  const std::string dir = ::testing::TempDir() + "/freefloat-hindsight-run";
  std::filesystem::remove_all(dir);
  std::ostringstream progress;
  TrainerOptions hooks;
  hooks.progress = &progress;
  const RunSummary run = train_single_process(c, dir, hooks);
  EXPECT_EQ(run.env_steps, 1600);
  EXPECT_EQ(run.episodes, 16);
  // Updates follow env steps (0.25 per step after learning_starts), not the
  // three times as many transitions the replay received.
  EXPECT_LE(run.updates, 1600 / 4);
  EXPECT_GT(run.updates, 0);
}

}  // namespace
}  // namespace freefloat::training
