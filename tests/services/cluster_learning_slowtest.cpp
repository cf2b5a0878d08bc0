// Learning check of the cluster (issue 4): the issue 3 config
// (configs/reach3-fixed-base-random-target.yaml, 3-DOF fixed-base reach to
// a target drawn per episode) trained by `freefloat train --actors 2` - a
// learner, two actor processes and an evaluator talking over loopback - must
// learn as the single process does (tests/training/reach_learning_slowtest.cpp).
// Before the ingest window (docs/protocol.md) this run stayed at 0 %: the
// learner trained on data acted by weights 22 000-43 000 updates old.
//
// What is checked is the run's best snapshot (snapshots/best, picked by the
// run's own 20-episode evaluations) on 100 episodes it never saw, after
// 400 000 env steps, twice the single process's budget: the cluster's
// actors act on weights a few hundred updates old and are not
// deterministic, and its newest snapshot swings between evaluations (three
// session 7 runs: newest 62 / 76 % at 200 000 steps, 79 % at 400 000; best
// 68 / 90 %, 94 %; docs/learning.md, "The cluster's data lag").
// Not a timing: only the env-step budget is fixed.
#include "cluster_support.hpp"

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/run_files.hpp"

#include <iostream>

namespace {

TEST(ClusterLearning, TwoActorsLearnTheIssue3ReachAsOneProcessDoes) {
  TempDir dir("cluster-learning");
  const std::string config_path =
      std::string(FREEFLOAT_SOURCE_DIR) + "/configs/reach3-fixed-base-random-target.yaml";
  const fs::path run = dir.path() / "run";
  Process train(
      {"train", "--config", config_path, "--actors", "2", "--max-env-steps", "400000", "--run-dir",
       run.string(), "--no-report"},
      dir.path() / "train.log");
  ASSERT_EQ(train.wait(std::chrono::minutes(40)), 0) << read_text(dir.path() / "train.log");
  const auto config = freefloat::training::load_train_config(config_path);

  // The learner's stale-data gauge stayed near the window's size
  // (2 actors x 4 batches x 64 transitions, one update per env step).
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_LT(j.value("freefloat_learner_ingest_lag_updates", 1e9), 2000.0);

  const auto best = freefloat::training::read_best_record(run.string());
  ASSERT_TRUE(best.has_value()) << read_text(run / "logs" / "evaluator.log");
  const freefloat::policy::PolicySnapshot snapshot =
      freefloat::policy::load_snapshot((run / "snapshots" / "best").string());
  EXPECT_EQ(snapshot.metadata.policy_version, best->policy_version);
  const freefloat::policy::Policy policy(snapshot);
  freefloat::evaluator::SuiteOptions suite;
  suite.episodes = 100;
  suite.seed = 424242;
  const auto eval = freefloat::evaluator::evaluate(policy, config.scenario, suite);
  std::cerr << freefloat::evaluator::to_text(eval);
  EXPECT_GE(eval.success_rate, 0.80);
}

}  // namespace
