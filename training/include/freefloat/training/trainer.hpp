// The single-process trainer (`freefloat train --single-process`): a
// Collector stepping the envs in this process feeds the same
// training::LearnerLoop the cluster's learner service runs (replay, rate
// limiter, DDPG/TD3, versions, snapshots, checkpoints, resume, budgets,
// metrics.jsonl in the cluster's format), and every snapshot is scored on
// the run's fixed suite right away (eval/, snapshots/best, an "evaluation"
// line in metrics.jsonl). For debugging, tests and small runs.
//
// Loop: collect one control step of every env -> insert the transitions ->
// run the updates the rate limiter allows (updates_per_env_step, once
// learning_starts transitions are in) -> snapshot, checkpoint and metrics
// when due -> a progress line every report_seconds. Stops at the env-step or
// time budget, or when `stop` turns true (Ctrl-C), and then writes a final
// snapshot, evaluation and checkpoint.
//
// Run directory: the cluster's layout (docs/configuration.md, "Run
// directory"): config.yaml, metrics.jsonl, episodes.jsonl,
// snapshots/policy-<version>.pb (+ latest, best), eval/policy-<version>.json,
// best.json, checkpoints/, summary.json. A resumed run (options.resume)
// continues counters, networks, optimiser, normaliser and limiter from the
// newest checkpoint; its envs start from a seed derived from the resume count.
#pragma once

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/training/train_config.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>

namespace freefloat::training {

struct RunSummary {
  std::string run_dir;
  std::int64_t env_steps = 0;
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  double wall_seconds = 0.0;
  std::uint64_t final_policy_version = 0;
  std::string final_snapshot;  // path
  evaluator::EvalSummary final_evaluation;
  bool stopped_early = false;  // by stop request, not by budget
  std::uint32_t resumes = 0;   // how many times this run has been resumed
};

struct TrainerOptions {
  std::ostream* progress = nullptr;         // progress lines (stderr by default in the CLI)
  const std::atomic<bool>* stop = nullptr;  // set to true to stop cleanly
  bool resume = false;                      // continue RUN_DIR from its newest checkpoint
  // Budgets instead of the config's, counting the whole run (resumed totals
  // included; 0 = unlimited).
  std::optional<std::int64_t> max_env_steps{};
  std::optional<double> max_minutes{};
};

// Throws std::invalid_argument / common::ConfigError on an invalid config,
// std::runtime_error if the run directory cannot be written.
RunSummary train_single_process(const TrainConfig& config, const std::string& run_dir,
                                const TrainerOptions& options = {});

}  // namespace freefloat::training
