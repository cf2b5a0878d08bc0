// `freefloat train` (without --single-process, and `train --resume`): a
// learner, K actors and an evaluator as child processes of the same binary
// (/proc/self/exe) on this machine, on loopback with ephemeral ports (RUN_DIR/endpoints.json).
// Shows live progress from the learner's status, stops at the budget (the learner stops itself), at
// max_minutes or on `stop` (Ctrl-C: SIGTERM to the children, wait, final snapshot), and restarts
// nothing. Child logs go to RUN_DIR/logs/{learner,actor-<i>,evaluator}.log.
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/training/train_config.hpp"

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

namespace freefloat::services {

struct LocalClusterOptions {
  training::TrainConfig config;  // resolved; budgets inside
  std::string run_dir;
  // Continue run_dir (`train --resume`): the learner resumes from its newest
  // checkpoint; `config` must be the run's own (RUN_DIR/config.yaml).
  bool resume = false;
  // Whole-run budgets overriding the config's without changing it (resume:
  // the run's config.yaml stays as it is); resumed totals count.
  std::optional<std::int64_t> max_env_steps;
  std::optional<double> max_minutes;
  int actors = 2;
  int envs_per_actor = 0;  // 0: config envs / actors (at least 1)
  std::string binary = "/proc/self/exe";
  const StopFlag* stop = nullptr;
  std::ostream* progress = nullptr;  // std::cerr when null
  // Progress on a terminal: one line redrawn in place (carriage return) every
  // report interval; otherwise one line per interval (logs, pipes).
  bool redraw_progress = false;
};

struct LocalClusterSummary {
  std::int64_t env_steps = 0;
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  std::int64_t episodes_diverged = 0;  // of those, cut short by a physics divergence
  bool from_learner_summary = false;   // counts read from RUN_DIR/summary.json
  std::uint64_t weights_version = 0;
  int evaluations = 0;
  bool stopped_early = false;
  int learner_restarts = 0;  // times a failed learner was resumed from its checkpoint
};

LocalClusterSummary run_local_cluster(const LocalClusterOptions& options);

// `freefloat bench cluster`: env steps per second of a learner + K actors on
// this machine (no evaluator), measured from the learner's status over
// `seconds` after `warmup_seconds`. With `learn` false, learning_starts is
// set beyond reach so the learner only ingests (collection throughput);
// with it, the config's rate limiter ties env steps to updates.
struct ClusterRate {
  int actors = 0;
  int envs_per_actor = 0;
  double seconds = 0.0;
  double env_steps_per_s = 0.0;
  double updates_per_s = 0.0;
  std::int64_t env_steps = 0;  // during the measured window
};
ClusterRate measure_cluster(const LocalClusterOptions& options, double warmup_seconds,
                            double seconds, bool learn);

}  // namespace freefloat::services
