// The single-process trainer (`freefloat train --single-process`): an
// experience Collector, a replay buffer and a DDPG/TD3 learner in one
// process, with periodic seeded evaluation and snapshots. For debugging,
// tests and small runs; the multi-process cluster reuses the same pieces.
//
// Loop: collect one control step of every env -> insert the transitions ->
// run updates to keep updates/transition at the configured ratio (once the
// replay holds learning_starts transitions) -> every report interval print a
// progress line and append to metrics.jsonl -> every evaluation interval
// write a snapshot and score it on the fixed suite. Stops at the env-step or
// time budget, or when stop_requested() turns true (Ctrl-C), and then writes
// a final snapshot and evaluation.
//
// Run directory (created if missing):
//   config.yaml          the resolved config, as used
//   metrics.jsonl        one JSON object per report interval
//   snapshots/policy-<version>.pb, snapshots/latest (copy of the newest)
//   eval/policy-<version>.json  evaluation of each snapshot
//   summary.json         the final figures
#pragma once

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/training/train_config.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <iosfwd>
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
};

struct TrainerHooks {
  std::ostream* progress = nullptr;         // progress lines (stderr by default in the CLI)
  const std::atomic<bool>* stop = nullptr;  // set to true to stop cleanly
};

// Throws std::invalid_argument / common::ConfigError on an invalid config,
// std::runtime_error if the run directory cannot be written.
RunSummary train_single_process(const TrainConfig& config, const std::string& run_dir,
                                const TrainerHooks& hooks = {});

}  // namespace freefloat::training
