// learner.decision_interval on the training side: the config key, what it
// refuses, and the snapshots a run writes (which the actors, the evaluator
// and the bridge run through policy::Controller).
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace freefloat::training {
namespace {

TEST(DecisionIntervalConfig, RoundTripsChangesTheHashAndReachesTheCollector) {
  const TrainConfig c = parse_train_config(
      "scenario: reach\nlearner: {decision_interval: 4, joint_rate_feedback: [1, 1, 1, 1, 1, 1]}\n",
      "test.yaml");
  EXPECT_EQ(c.collector.decision_interval, 4);
  EXPECT_EQ(c.collector.held_rate_feedback, (std::vector<double>{1, 1, 1, 1, 1, 1}));
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(again.learner.decision_interval, 4);
  EXPECT_EQ(config_hash(again), config_hash(c));
  const TrainConfig plain = parse_train_config("scenario: reach\n", "plain");
  EXPECT_EQ(plain.collector.decision_interval, 1);
  EXPECT_EQ(to_yaml(plain).find("decision_interval"), std::string::npos);  // old hashes kept
  EXPECT_NE(config_hash(plain), config_hash(c));
  EXPECT_THAT(
      [] {
        parse_train_config("scenario: reach\nhindsight_goals: 2\nlearner: {decision_interval: 3}\n",
                           "her.yaml");
      },
      ::testing::ThrowsMessage<common::ConfigError>(
          ::testing::HasSubstr("needs learner.decision_interval 1 (got 3)")));
  EXPECT_THROW(
      parse_train_config("scenario: reach\nlearner: {decision_interval: 0}\n", "zero.yaml"),
      common::ConfigError);
}

TEST(DecisionIntervalConfig, ASingleProcessRunLearnsOverDecisionsAndRecordsThemInItsSnapshots) {
  const TrainConfig c = parse_train_config(
      "scenario: reach3-fixed-base\nenvs: 2\nmax_env_steps: 1600\nlearning_starts: 100\n"
      "random_steps: 0\nupdates_per_env_step: 0.25\nscenario_overrides: {episode_steps: 100}\n"
      "learner: {hidden: [16, 16], batch_size: 32, decision_interval: 4,\n"
      "  joint_rate_feedback: [0.5, 0.25, 2]}\n"
      "evaluation: {every_env_steps: 800, episodes: 2}\n",
      "test.yaml");
  const std::string dir = ::testing::TempDir() + "/freefloat-decision-interval-run";
  std::filesystem::remove_all(dir);
  std::ostringstream progress;
  TrainerOptions hooks;
  hooks.progress = &progress;
  const RunSummary run = train_single_process(c, dir, hooks);
  EXPECT_EQ(run.env_steps, 1600);  // env steps stay control steps
  // 0.25 per env step once learning_starts (100) decisions are in the
  // replay, i.e. after 400 of the 1600 env steps, plus the rate limiter's
  // error buffer (100 updates ahead of that ratio).
  EXPECT_EQ(run.updates, 0.25 * (1600 - 400) + 100);
  const policy::PolicySnapshot s = policy::load_snapshot(dir + "/snapshots/latest");
  EXPECT_EQ(s.decision_interval, 4);
  EXPECT_FALSE(s.rate_feedback.empty());
  // Its evaluations ran (through the Controller): one line per snapshot.
  std::ifstream metrics(dir + "/metrics.jsonl");
  int evaluations = 0;
  for (std::string line; std::getline(metrics, line);)
    if (line.find("\"event\":\"evaluation\"") != std::string::npos) ++evaluations;
  EXPECT_GE(evaluations, 2) << progress.str();
}

}  // namespace
}  // namespace freefloat::training
