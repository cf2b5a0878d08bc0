#include "freefloat/training/learner_loop.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/trainer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::training {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

// reach3: 64 transitions before the first update, one update per env step,
// a snapshot every 100 env steps, a checkpoint only at the end.
TrainConfig small_config() {
  return parse_train_config(
      "scenario: reach3\nseed: 3\nenvs: 2\nmax_env_steps: 0\nlearning_starts: 64\n"
      "random_steps: 0\nreport_seconds: 0.1\n"
      "learner:\n  hidden: [16, 16]\n  batch_size: 32\n  normalize_observations: true\n"
      "evaluation:\n  every_env_steps: 100\n  episodes: 2\n"
      "checkpoint:\n  every_seconds: 0\n  keep: 3\n",
      "small.yaml");
}

std::string fresh_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/freefloat-learner-loop-" + name;
  fs::remove_all(dir);
  return dir;
}

// Feeds `steps` transitions of random data, one env step each, running
// the updates the limiter allows after each, as the single-process trainer does.
class Feeder {
 public:
  explicit Feeder(const envs::Env& env)
      : obs_(env.observation_size()), next_(env.observation_size()), action_(env.action_size()) {}

  // Rewards of the fed transitions: drawn, or this value (a poisoned batch).
  std::optional<float> reward;

  void feed(LearnerLoop& loop, int steps) {
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (int i = 0; i < steps; ++i, ++step_) {
      for (auto& x : obs_) x = n(rng_);
      for (auto& x : next_) x = n(rng_);
      for (auto& x : action_) x = std::tanh(n(rng_));
      loop.observe(Eigen::Map<const Eigen::MatrixXf>(obs_.data(), obs_.size(), 1));
      const float r = n(rng_);
      loop.insert(obs_.data(), action_.data(), reward.value_or(r), next_.data(), 0.99f);
      loop.add_env_steps(1);
      if (step_ % 25 == 24)
        loop.episode_end({.episode_return = 1.0, .length = 25, .success = step_ % 50 == 49});
      loop.flush_episodes();
      loop.run_updates(std::chrono::hours(1));
      loop.tick();
    }
  }

 private:
  std::mt19937 rng_{11};
  int step_ = 0;
  std::vector<float> obs_, next_, action_;
};

TEST(LearnerLoop, UpdatesFollowTheRateLimiterAndVersionsOnlyGrow) {
  const TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = fresh_dir("rate"), .publish_every_updates = 10, .log = &log},
                   env.model(), env.observation_layout());
  std::vector<std::uint64_t> published;
  loop.on_publish = [&](const policy::PolicySnapshot& s, std::uint64_t v) {
    EXPECT_EQ(s.metadata.policy_version, v);
    published.push_back(v);
  };
  loop.start();
  ASSERT_EQ(published, std::vector<std::uint64_t>{1});
  Feeder feeder(env);
  feeder.feed(loop, 63);
  EXPECT_EQ(loop.counters().updates, 0) << "no update before learning_starts";
  feeder.feed(loop, 137);
  // RateLimiter: from learning_starts on, the learner may run at most
  // error_buffer (100) updates ahead of one per env step.
  const LearnerLoopCounters k = loop.counters();
  EXPECT_EQ(k.env_steps, 200);
  EXPECT_EQ(k.transitions, 200);
  EXPECT_EQ(k.updates, (200 - 64) + 100);
  for (std::size_t i = 1; i < published.size(); ++i) EXPECT_GT(published[i], published[i - 1]);
  // A new version every 10 updates, plus the ones snapshots at 100 and 200
  // env steps took of weights not yet published.
  EXPECT_GE(published.size(), 1u + static_cast<std::size_t>(k.updates / 10));
  EXPECT_EQ(k.weights_version, published.back());
  EXPECT_EQ(k.episodes, 8);
  EXPECT_DOUBLE_EQ(loop.recent_success_rate(), 0.5);
}

TEST(LearnerLoop, SnapshotsAtTheirIntervalAndTheEndThenASummaryAndACheckpoint) {
  const TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("snapshots");
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
  std::vector<std::uint64_t> snapshot_env_steps;
  loop.on_snapshot = [&](const policy::PolicySnapshot& s, const std::string& path) {
    EXPECT_TRUE(fs::exists(path)) << path;
    snapshot_env_steps.push_back(s.metadata.env_steps);
  };
  loop.start();
  Feeder(env).feed(loop, 350);
  EXPECT_EQ(snapshot_env_steps, (std::vector<std::uint64_t>{100, 200, 300}));
  const LearnerLoopSummary s = loop.finish(false, [] { return std::string(R"({"extra": 5})"); });
  EXPECT_EQ(snapshot_env_steps.back(), 350u);
  EXPECT_TRUE(fs::exists(s.final_snapshot));
  EXPECT_TRUE(fs::exists(s.final_checkpoint));
  EXPECT_EQ(read_checkpoint(s.final_checkpoint).counters.env_steps, 350);
  const auto summary = nlohmann::json::parse(common::read_file(dir + "/summary.json"));
  EXPECT_EQ(summary["env_steps"], 350);
  EXPECT_EQ(summary["updates"], s.counters.updates);
  EXPECT_EQ(summary["final_policy_version"], s.counters.weights_version);
  EXPECT_EQ(summary["extra"], 5);
  // metrics.jsonl: the learner's series, the last line at the final totals.
  std::ifstream metrics(dir + "/metrics.jsonl");
  std::string line, last;
  while (std::getline(metrics, line)) last = line;
  const auto j = nlohmann::json::parse(last);
  EXPECT_EQ(j["freefloat_learner_env_steps_total"], 350);
  EXPECT_EQ(j["freefloat_learner_updates_total"], s.counters.updates);
  EXPECT_EQ(j["freefloat_learner_episodes_total"], 14);
  EXPECT_GT(j["freefloat_learner_run_dir_free_bytes"].get<double>(), 0.0);
  // episodes.jsonl: one line per episode, stamped with the loop's env steps.
  std::ifstream episodes(dir + "/episodes.jsonl");
  int lines = 0;
  while (std::getline(episodes, line)) {
    ++lines;
    EXPECT_EQ(nlohmann::json::parse(line)["env_steps"], 25 * lines);
  }
  EXPECT_EQ(lines, 14);
}

TEST(LearnerLoop, AResumedRunContinuesItsCountersVersionsAndBudget) {
  const TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("resume");
  std::ostringstream log;
  LearnerLoopSummary first;
  {
    LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
    loop.start();
    Feeder(env).feed(loop, 150);
    first = loop.finish(false);
  }
  LearnerLoop loop(c, {.run_dir = dir, .resume = true, .max_env_steps = 250, .log = &log},
                   env.model(), env.observation_layout());
  EXPECT_THAT(loop.resumed_from(), HasSubstr("checkpoints"));
  EXPECT_THAT(log.str(), HasSubstr("resumed from"));
  const LearnerLoopCounters k = loop.counters();
  EXPECT_EQ(k.env_steps, 150);
  EXPECT_EQ(k.updates, first.counters.updates);
  EXPECT_EQ(k.episodes, first.counters.episodes);
  EXPECT_EQ(k.resumes, 1u);
  std::uint64_t started_at = 0;
  loop.on_publish = [&](const policy::PolicySnapshot&, std::uint64_t v) {
    if (started_at == 0) started_at = v;
  };
  loop.start();
  EXPECT_GT(started_at, first.counters.weights_version);
  EXPECT_FALSE(loop.budget_reached());
  Feeder(env).feed(loop, 100);
  EXPECT_TRUE(loop.budget_reached()) << "the budget counts the whole run";
  EXPECT_EQ(loop.finish(false).counters.env_steps, 250);
}

TEST(LearnerLoop, ResumeRefusesAnotherRunsConfig) {
  TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("refuse");
  std::ostringstream log;
  {
    LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
    loop.start();
    loop.finish(false);
  }
  c.learner.batch_size = 64;
  try {
    LearnerLoop loop(c, {.run_dir = dir, .resume = true, .log = &log}, env.model(),
                     env.observation_layout());
    FAIL() << "resumed with another config";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("resume with the run's own RUN_DIR/config.yaml"));
  }
}

// A transition that got past the edge with an absurd reward (the codec
// bounds them, the replay refuses non-finite ones; 3e38 passes both here)
// must not put a NaN into the weights or stop the learner.
TEST(LearnerLoop, AnUpdateWhoseLossIsNotFiniteIsUndoneAndCounted) {
  const TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("poison");
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
  loop.start();
  Feeder feeder(env);
  feeder.feed(loop, 150);
  ASSERT_EQ(loop.counters().updates_undone, 0);
  feeder.reward = 3e38f;
  feeder.feed(loop, 40);
  feeder.reward.reset();
  feeder.feed(loop, 60);
  EXPECT_EQ(loop.counters().updates, (250 - 64) + 100) << "undone updates still count";
  // The publishes on the way (every 100 updates) and the final checkpoint
  // check the state; the final snapshot and checkpoint are finite.
  const LearnerLoopSummary s = loop.finish(false);
  EXPECT_GT(s.counters.updates_undone, 0);
  EXPECT_THAT(log.str(), HasSubstr("holds NaN or infinite values: undone"));
  EXPECT_NO_THROW(policy::load_snapshot(s.final_snapshot));
  EXPECT_NO_THROW(read_checkpoint(s.final_checkpoint));
  const auto summary = nlohmann::json::parse(common::read_file(dir + "/summary.json"));
  EXPECT_EQ(summary["updates_undone"], s.counters.updates_undone);
}

// A snapshot or checkpoint that cannot be written (here its folder is a
// file; a full disk alike) is counted and said once, and training goes on;
// once the folder is back both are written again.
TEST(LearnerLoop, UnwritableSnapshotsAndCheckpointsAreCountedAndTrainingGoesOn) {
  TrainConfig c = small_config();
  c.checkpoint.every_seconds = 0.001;
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("unwritable");
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
  loop.start();
  Feeder feeder(env);
  feeder.feed(loop, 120);
  ASSERT_TRUE(fs::exists(dir + "/checkpoints"));
  for (const char* sub : {"/snapshots", "/checkpoints"}) {
    fs::rename(dir + sub, dir + sub + std::string(".away"));
    std::ofstream(dir + sub) << "not a folder";
  }
  const std::int64_t updates_before = loop.counters().updates;
  feeder.feed(loop, 200);  // two snapshot intervals, many checkpoint ones
  EXPECT_EQ(loop.counters().snapshot_write_failures, 2);
  EXPECT_GE(loop.counters().checkpoint_write_failures, 2);
  EXPECT_EQ(loop.counters().updates, updates_before + 200) << "training stopped";
  const std::string said = log.str();
  for (const char* what : {"cannot write the snapshot: ", "cannot write the checkpoint: "}) {
    const auto first = said.find(what);
    ASSERT_NE(first, std::string::npos) << said;
    EXPECT_EQ(said.find(what, first + 1), std::string::npos) << "said once: " << said;
  }
  for (const char* sub : {"/snapshots", "/checkpoints"}) {
    fs::remove(dir + sub);
    fs::rename(dir + sub + std::string(".away"), dir + sub);
  }
  feeder.feed(loop, 100);
  EXPECT_THAT(log.str(), HasSubstr("snapshots are written again (2 failed in all)"));
  EXPECT_THAT(log.str(), HasSubstr("checkpoints are written again"));
  const LearnerLoopSummary s = loop.finish(false);
  EXPECT_NO_THROW(policy::load_snapshot(s.final_snapshot));
  const auto summary = nlohmann::json::parse(common::read_file(dir + "/summary.json"));
  EXPECT_EQ(summary["snapshot_write_failures"], 2);
  EXPECT_EQ(summary["checkpoint_write_failures"], s.counters.checkpoint_write_failures);
}

// Below the low-disk threshold one line says how much is left and what is
// lost when it fills; it is said once, not at every metrics write.
TEST(LearnerLoop, LowFreeSpaceIsSaidOnceWithWhatItCosts) {
  TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("low-disk");
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = dir, .log = &log, .low_disk_bytes = 1e18}, env.model(),
                   env.observation_layout());
  loop.start();
  Feeder feeder(env);
  feeder.feed(loop, 150);
  loop.finish(false);
  const std::string said = log.str();
  const std::string line = dir + " has ";
  const auto first = said.find(line);
  ASSERT_NE(first, std::string::npos) << said;
  EXPECT_NE(said.find("MiB free; training goes on when it fills", first), std::string::npos)
      << said;
  EXPECT_EQ(said.find(line, first + 1), std::string::npos) << "said once: " << said;
  EXPECT_EQ(said.find("has space again"), std::string::npos) << said;
}

// With snapshots.keep_last 2 a run of ten snapshot intervals keeps a few
// versioned files, not ten; `latest` is the newest, and none was evaluated
// here, so each stays until four more have been written.
TEST(LearnerLoop, SnapshotRetentionBoundsTheVersionedFiles) {
  TrainConfig c = small_config();
  c.snapshots = {.keep_last = 2, .keep_every = 0};
  const envs::Env env(c.scenario);
  const std::string dir = fresh_dir("retention");
  std::ostringstream log;
  LearnerLoop loop(c, {.run_dir = dir, .log = &log}, env.model(), env.observation_layout());
  int snapshots = 0;
  loop.on_snapshot = [&](const policy::PolicySnapshot&, const std::string&) { ++snapshots; };
  loop.start();
  Feeder(env).feed(loop, 1000);
  EXPECT_EQ(snapshots, 10);
  int versioned = 0;
  for (const auto& e : fs::directory_iterator(dir + "/snapshots"))
    versioned += e.path().filename().string().starts_with("policy-") ? 1 : 0;
  EXPECT_EQ(versioned, 4);
  EXPECT_TRUE(fs::exists(dir + "/snapshots/latest"));
  EXPECT_TRUE(fs::exists(dir + "/snapshots/policy-" +
                         std::to_string(loop.counters().latest_snapshot_version) + ".pb"));
}

TEST(LearnerLoop, RefusesBadOptions) {
  TrainConfig c = small_config();
  const envs::Env env(c.scenario);
  std::ostringstream log;
  EXPECT_THROW(
      LearnerLoop(c, {.run_dir = fresh_dir("bad"), .publish_every_updates = 0, .log = &log},
                  env.model(), env.observation_layout()),
      std::invalid_argument);
  c.learning_starts = 8;  // below the batch size
  EXPECT_THROW(LearnerLoop(c, {.run_dir = fresh_dir("bad2"), .log = &log}, env.model(),
                           env.observation_layout()),
               std::invalid_argument);
}

// The single-process trainer on the loop: checkpoints, --resume and the
// cluster's metrics series.
TEST(Trainer, ASingleProcessRunResumesFromItsCheckpoint) {
  TrainConfig c = small_config();
  c.max_env_steps = 300;
  const std::string dir = fresh_dir("trainer-resume");
  std::ostringstream progress;
  TrainerOptions options;
  options.progress = &progress;
  const RunSummary first = train_single_process(c, dir, options);
  EXPECT_EQ(first.env_steps, 300);
  EXPECT_EQ(first.resumes, 0u);
  ASSERT_FALSE(list_checkpoints(dir).empty());
  options.resume = true;
  options.max_env_steps = 600;
  const RunSummary second = train_single_process(c, dir, options);
  EXPECT_EQ(second.env_steps, 600);
  EXPECT_EQ(second.resumes, 1u);
  EXPECT_GT(second.updates, first.updates);
  EXPECT_GT(second.final_policy_version, first.final_policy_version);
  EXPECT_THAT(progress.str(), HasSubstr("[train] resumed from"));
  // Evaluations of both invocations, and the cluster's series in metrics.jsonl.
  std::ifstream metrics(dir + "/metrics.jsonl");
  std::string line;
  int evaluations = 0;
  double last_env_steps = 0;
  while (std::getline(metrics, line)) {
    const auto j = nlohmann::json::parse(line);
    if (j.value("event", "") == "evaluation") ++evaluations;
    if (j.contains("freefloat_learner_env_steps_total"))
      last_env_steps = j["freefloat_learner_env_steps_total"].get<double>();
  }
  EXPECT_EQ(evaluations, 6);  // every 100 env steps
  EXPECT_EQ(last_env_steps, 600);
}

}  // namespace
}  // namespace freefloat::training
