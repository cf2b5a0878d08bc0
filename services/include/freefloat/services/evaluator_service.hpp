// `freefloat evaluator`: follows RUN_DIR/snapshots/latest and scores every
// new snapshot on the run's fixed suite (RUN_DIR/config.yaml: scenario,
// evaluation.episodes, evaluation.seed; no exploration noise), writing
// eval/policy-<N>.json and an {"event":"evaluation"} line to metrics.jsonl
// (training::run_files.hpp). A torn or corrupted snapshot is refused (logged
// once) and the previous good one stays the newest evaluated. On `stop` it
// evaluates the newest snapshot once more if it has not yet, then returns.
#pragma once

#include "freefloat/services/cluster.hpp"

#include <cstdint>
#include <iosfwd>
#include <string>

namespace freefloat::services {

struct EvaluatorServiceOptions {
  std::string run_dir;
  double poll_seconds = 0.5;
  const StopFlag* stop = nullptr;
  std::ostream* log = nullptr;  // std::cerr when null
};

struct EvaluatorSummary {
  int evaluations = 0;
  std::uint64_t last_version = 0;
  double last_success_rate = 0.0;
};

EvaluatorSummary run_evaluator(const EvaluatorServiceOptions& options);

}  // namespace freefloat::services
