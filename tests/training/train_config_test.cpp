#include "freefloat/training/train_config.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace freefloat::training {
namespace {

using ::testing::HasSubstr;

TEST(TrainConfig, DefaultsFollowSpecSection6) {
  const TrainConfig c = default_train_config("reach");
  EXPECT_EQ(c.scenario.name, "reach");
  EXPECT_EQ(c.learner.hidden, (std::vector<int>{400, 300}));
  EXPECT_DOUBLE_EQ(c.learner.tau, 0.001);
  EXPECT_DOUBLE_EQ(c.learner.gamma, 0.99);
  EXPECT_EQ(c.learner.batch_size, 128);
  EXPECT_EQ(c.learner.replay_capacity, 50000);
  EXPECT_DOUBLE_EQ(c.collector.gamma, c.learner.gamma);
}

TEST(TrainConfig, ParsesOverridesAndRoundTripsThroughYaml) {
  const TrainConfig c = parse_train_config(
      "scenario: reach3\nseed: 4\nenvs: 3\nmax_env_steps: 1000\n"
      "scenario_overrides:\n  reward:\n    d0: 0.2\n"
      "learner:\n  hidden: [32, 16]\n  algorithm: td3\n"
      "evaluation:\n  episodes: 5\n",
      "test.yaml");
  EXPECT_EQ(c.scenario.name, "reach3");
  EXPECT_DOUBLE_EQ(c.scenario.reward.d0, 0.2);
  EXPECT_EQ(c.collector.envs, 3);
  EXPECT_EQ(c.learner.algorithm, learner::Algorithm::kTd3);
  EXPECT_EQ(c.evaluation.episodes, 5);
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(to_yaml(again), to_yaml(c));
  EXPECT_EQ(config_hash(again), config_hash(c));
  TrainConfig other = c;
  other.seed = 5;
  EXPECT_NE(config_hash(other), config_hash(c));
}

// Snapshot retention is written only when it is not the default, so the
// configs (and hashes) of runs from before it existed stay the same.
TEST(TrainConfig, SnapshotRetentionRoundTripsAndTheDefaultLeavesTheYamlAsItWas) {
  const TrainConfig plain = parse_train_config("scenario: reach3\n", "plain.yaml");
  EXPECT_EQ(plain.snapshots.keep_last, 50);
  EXPECT_EQ(plain.snapshots.keep_every, 10);
  EXPECT_EQ(to_yaml(plain).find("snapshots"), std::string::npos) << to_yaml(plain);
  const TrainConfig c = parse_train_config(
      "scenario: reach3\nsnapshots:\n  keep_last: 5\n  keep_every: 0\n", "kept.yaml");
  EXPECT_EQ(c.snapshots.keep_last, 5);
  EXPECT_EQ(c.snapshots.keep_every, 0);
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(again.snapshots, c.snapshots);
  EXPECT_NE(config_hash(c), config_hash(plain));
  EXPECT_THROW(parse_train_config("snapshots:\n  keep_last: -1\n", "bad.yaml"), std::exception);
  EXPECT_THROW(parse_train_config("snapshots:\n  keep: 3\n", "bad.yaml"), std::exception);
}

TEST(TrainConfig, BadKeysAndValuesNameTheKey) {
  const auto error = [](const std::string& yaml) {
    try {
      parse_train_config(yaml, "bad.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(error("envz: 3\n"), HasSubstr("unknown key 'envz'"));
  EXPECT_THAT(error("envs: 0\n"), HasSubstr("envs"));
  EXPECT_THAT(error("learner:\n  tau: 2\n"), HasSubstr("learner.tau"));
  EXPECT_THAT(error("evaluation:\n  episods: 3\n"), HasSubstr("episods"));
  EXPECT_THAT(error("scenario: no-such-scenario\n"), HasSubstr("no-such-scenario"));
  EXPECT_THAT(error("learning_starts: 10\n"), HasSubstr("learning_starts"));
}

TEST(Trainer, ShortRunWritesAResumableRunDirectory) {
  TrainConfig c = parse_train_config(
      "scenario: reach3\nseed: 2\nenvs: 2\nmax_env_steps: 400\nlearning_starts: 64\n"
      "random_steps: 100\nreport_seconds: 0.1\n"
      "scenario_overrides:\n  episode_steps: 50\n"
      "learner:\n  hidden: [16, 16]\n  batch_size: 32\n  normalize_observations: true\n"
      "evaluation:\n  every_env_steps: 200\n  episodes: 2\n",
      "short.yaml");
  const std::string dir = ::testing::TempDir() + "/freefloat-train-test";
  std::filesystem::remove_all(dir);
  std::ostringstream progress;
  TrainerOptions hooks;
  hooks.progress = &progress;
  const RunSummary s = train_single_process(c, dir, hooks);
  EXPECT_EQ(s.env_steps, 400);
  // The cluster's rate limiter: one update per env step from learning_starts
  // (64) on, up to its error buffer (100 updates) ahead of that ratio.
  EXPECT_EQ(s.updates, (400 - 64) + 100);
  EXPECT_EQ(s.episodes, 400 / 50);
  EXPECT_TRUE(std::filesystem::exists(dir + "/config.yaml"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/summary.json"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/episodes.jsonl"));
  EXPECT_FALSE(list_checkpoints(dir).empty());
  // Snapshots at 200 and 400 env steps; the end of the run coincides with
  // the second, so no third, identical snapshot is written or evaluated.
  int evaluated = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/eval"))
    evaluated += e.is_regular_file();
  EXPECT_EQ(evaluated, 2);
  EXPECT_TRUE(std::filesystem::exists(dir + "/eval/policy-" +
                                      std::to_string(s.final_policy_version) + ".json"));
  const policy::PolicySnapshot latest = policy::load_snapshot(dir + "/snapshots/latest");
  EXPECT_EQ(latest.metadata.policy_version, s.final_policy_version);
  EXPECT_EQ(latest.metadata.scenario_name, "reach3");
  EXPECT_EQ(latest.metadata.env_steps, 400u);
  EXPECT_EQ(latest.metadata.config_hash, config_hash(c));
  EXPECT_EQ(latest.network.input_size(),
            static_cast<int>(latest.metadata.observation_names.size()));
  // metrics.jsonl: every line is a JSON object; evaluations are among them.
  std::ifstream metrics(dir + "/metrics.jsonl");
  std::string line;
  int evaluations = 0, lines = 0;
  while (std::getline(metrics, line)) {
    const auto j = nlohmann::json::parse(line);
    ++lines;
    if (j.value("event", "") == "evaluation") ++evaluations;
  }
  EXPECT_EQ(evaluations, 2);
  EXPECT_GT(lines, evaluations);
  EXPECT_THAT(progress.str(), HasSubstr("[train] done"));
  // The written config reproduces the run's config.
  const TrainConfig reread = load_train_config(dir + "/config.yaml");
  EXPECT_EQ(config_hash(reread), config_hash(c));
}

// `train --resume` names what a given config changes; budgets may change.
TEST(TrainConfig, DifferencesNameEachKeyAndIgnoreTheBudgets) {
  const TrainConfig run = parse_train_config(
      "scenario: reach3\nseed: 4\nmax_env_steps: 1000\nlearner: {batch_size: 32}\n", "run");
  TrainConfig same = run;
  same.max_env_steps = 5000;
  same.max_minutes = 3;
  EXPECT_TRUE(config_differences(run, same).empty());
  const TrainConfig other = parse_train_config(
      "scenario: reach\nseed: 4\nmax_env_steps: 1000\nlearner: {batch_size: 64}\n", "given");
  const auto d = config_differences(run, other);
  EXPECT_THAT(d, ::testing::Contains("scenario: reach3 in the run, reach given"));
  EXPECT_THAT(d, ::testing::Contains("learner.batch_size: 32 in the run, 64 given"));
  EXPECT_EQ(d.size(), 2u);
}

}  // namespace
}  // namespace freefloat::training

namespace freefloat::training {
namespace {

TEST(TrainConfig, PerJointScalesReachTheCollectorLearnerAndHash) {
  const TrainConfig c = parse_train_config(
      "scenario: reach\nlearner: {action_noise_scale: [0.5, 1, 1, 0.3, 1, 0.05],\n"
      "  actor_output_step_scale: [0.2, 1, 1, 0.2, 1, 0.02]}\n",
      "test.yaml");
  EXPECT_EQ(c.collector.noise_scale, (std::vector<double>{0.5, 1, 1, 0.3, 1, 0.05}));
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(again.collector.noise_scale, c.collector.noise_scale);
  EXPECT_EQ(again.learner.actor_output_step_scale, (std::vector<double>{0.2, 1, 1, 0.2, 1, 0.02}));
  EXPECT_EQ(config_hash(again), config_hash(c));
  const TrainConfig plain = parse_train_config("scenario: reach\n", "plain");
  EXPECT_NE(config_hash(plain), config_hash(c));
  // Unset, the key is not written, so runs made before it existed keep their hash.
  EXPECT_EQ(to_yaml(plain).find("action_noise_scale"), std::string::npos);
  EXPECT_EQ(to_yaml(plain).find("actor_output_step_scale"), std::string::npos);
}

}  // namespace
}  // namespace freefloat::training
