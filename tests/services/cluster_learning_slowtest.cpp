// Learning check of the cluster: the 3-DOF check config
// (configs/reach3-fixed-base-random-target.yaml, 3-DOF fixed-base reach to
// a target drawn per episode) trained by `freefloat train --actors 2` - a
// learner, two actor processes and an evaluator talking over loopback - must
// learn it (the single process: tests/training/reach_learning_slowtest.cpp).
// Before the ingest window (docs/protocol.md) this run stayed at 0 %: the
// learner trained on data acted by weights 22 000-43 000 updates old.
//
// What is checked: after the config's 200 000 env steps, the run's best
// snapshot (snapshots/best, picked by the run's own 20-episode evaluations)
// and its newest snapshot, each on 100 episodes the run never saw. Three
// measured runs (seeds 1-3, `freefloat bench learning --case
// configs/reach3-fixed-base-random-target.yaml --max-env-steps 200000
// --seeds 3`): 99 / 100 / 99 % for both snapshots (docs/learning.md, "The
// main job"); the bounds, 80 % and 70 %, leave room for the cluster's
// run-to-run spread (it is not deterministic: which weights act on which
// step depends on timing). From near 0 % at the first evaluation.
// Not a timing: only the env-step budget is fixed.
#include "cluster_support.hpp"

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/run_files.hpp"

#include <algorithm>
#include <cstdint>
#include <iostream>

namespace {

std::uint64_t lowest_eval_version(const fs::path& run) {
  std::uint64_t lowest = UINT64_MAX;
  for (const auto& e : fs::directory_iterator(run / "eval")) {
    const std::string n = e.path().stem().string();  // policy-<N>
    lowest = std::min<std::uint64_t>(lowest, std::stoull(n.substr(7)));
  }
  return lowest;
}

TEST(ClusterLearning, TwoActorsLearnTheRandomTargetReach) {
  TempDir dir("cluster-learning");
  const std::string config_path =
      std::string(FREEFLOAT_SOURCE_DIR) + "/configs/reach3-fixed-base-random-target.yaml";
  const fs::path run = dir.path() / "run";
  Process train({"train", "--config", config_path, "--actors", "2", "--max-env-steps", "200000",
                 "--run-dir", run.string(), "--no-report"},
                dir.path() / "train.log");
  ASSERT_EQ(train.wait(std::chrono::minutes(40)), 0) << read_text(dir.path() / "train.log");
  const auto config = freefloat::training::load_train_config(config_path);

  // The learner's stale-data gauge stayed near the window's size
  // (2 actors x 4 batches x 64 transitions, one update per env step).
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_LT(j.value("freefloat_learner_ingest_lag_updates", 1e9), 2000.0);

  // The evaluator's success rate rose: its first evaluation (25 000 env
  // steps) found next to nothing, and it printed every one of them.
  const std::string evaluator_log = read_text(run / "logs" / "evaluator.log");
  const auto first = nlohmann::json::parse(
      read_text(run / "eval" / ("policy-" + std::to_string(lowest_eval_version(run)) + ".json")));
  EXPECT_LE(first.at("success_rate").get<double>(), 0.2) << evaluator_log;
  std::cerr << evaluator_log;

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

  const freefloat::policy::Policy newest(
      freefloat::policy::load_snapshot((run / "snapshots" / "latest").string()));
  const auto final_eval = freefloat::evaluator::evaluate(newest, config.scenario, suite);
  std::cerr << freefloat::evaluator::to_text(final_eval);
  EXPECT_GE(final_eval.success_rate, 0.70);
}

}  // namespace
