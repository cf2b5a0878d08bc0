// Learning check of the cluster (issue 4): the issue 3 config
// (configs/reach3-fixed-base-random-target.yaml, 3-DOF fixed-base reach to
// a target drawn per episode) trained by `freefloat train --actors 2` - a
// learner, two actor processes and an evaluator talking over loopback - must
// learn as the single process does (tests/training/reach_learning_slowtest.cpp).
// Before the ingest window (docs/protocol.md) this run stayed at 0 %: the
// learner trained on data acted by weights 22 000-43 000 updates old.
// Not a timing: only the env-step budget is fixed.
#include "cluster_support.hpp"

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <iostream>

namespace {

TEST(ClusterLearning, TwoActorsLearnTheIssue3ReachAsOneProcessDoes) {
  TempDir dir("cluster-learning");
  const std::string config_path =
      std::string(FREEFLOAT_SOURCE_DIR) + "/configs/reach3-fixed-base-random-target.yaml";
  const fs::path run = dir.path() / "run";
  Process train(
      {"train", "--config", config_path, "--actors", "2", "--run-dir", run.string(), "--no-report"},
      dir.path() / "train.log");
  ASSERT_EQ(train.wait(std::chrono::minutes(40)), 0) << read_text(dir.path() / "train.log");
  const auto config = freefloat::training::load_train_config(config_path);

  // The learner's stale-data gauge stayed near the window's size
  // (2 actors x 4 batches x 64 transitions, one update per env step).
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_LT(j.value("freefloat_learner_ingest_lag_updates", 1e9), 2000.0);

  const freefloat::policy::Policy policy(
      freefloat::policy::load_snapshot((run / "snapshots" / "latest").string()));
  freefloat::evaluator::SuiteOptions suite;
  suite.episodes = 100;
  suite.seed = 424242;
  const auto eval = freefloat::evaluator::evaluate(policy, config.scenario, suite);
  std::cerr << freefloat::evaluator::to_text(eval);
  EXPECT_GE(eval.success_rate, 0.80);
}

}  // namespace
