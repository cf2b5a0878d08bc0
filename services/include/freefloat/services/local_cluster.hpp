// `freefloat train` (without --single-process): a learner, K actors and an
// evaluator as child processes of the same binary (/proc/self/exe) on this
// machine, on loopback with ephemeral ports (RUN_DIR/endpoints.json). Shows
// live progress from the learner's status, stops at the budget (the learner
// stops itself), at max_minutes or on `stop` (Ctrl-C: SIGTERM to the
// children, wait, final snapshot), and restarts nothing. Child logs go to
// RUN_DIR/logs/{learner,actor-<i>,evaluator}.log.
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/training/train_config.hpp"

#include <iosfwd>
#include <string>

namespace freefloat::services {

struct LocalClusterOptions {
  training::TrainConfig config;  // resolved; budgets inside
  std::string run_dir;
  int actors = 2;
  int envs_per_actor = 0;  // 0: config envs / actors (at least 1)
  std::string binary = "/proc/self/exe";
  const StopFlag* stop = nullptr;
  std::ostream* progress = nullptr;  // std::cerr when null
};

struct LocalClusterSummary {
  std::int64_t env_steps = 0;
  std::int64_t updates = 0;
  std::uint64_t weights_version = 0;
  int evaluations = 0;
  bool stopped_early = false;
};

LocalClusterSummary run_local_cluster(const LocalClusterOptions& options);

}  // namespace freefloat::services
