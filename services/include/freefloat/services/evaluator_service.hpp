// `freefloat evaluator`: a client of the learner's request socket, like the
// tools, with no folder shared with it. It learns the run's config with a
// discovery join, follows the learner's status for new snapshot versions,
// pulls each newest snapshot (verified like a file), scores it on the run's
// fixed suite (config.yaml's scenario, evaluation.episodes, evaluation.seed;
// no exploration noise) and reports the result back; the learner records it
// (eval/policy-<N>.json, snapshots/best, metrics.jsonl). Versions the run
// already scored (before a restart) are skipped. A learner that does not
// answer is retried (logged once); one that refuses (another run, another
// config) is an error. On `stop` it scores the newest snapshot once more if
// it has not yet, then returns; at the end of a run the learner waits for
// that report (LearnerServiceOptions::final_evaluation_timeout_s).
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <string>

namespace freefloat::services {

struct EvaluatorServiceOptions {
  std::string requests;             // the learner's request socket, tcp://HOST:PORT
  transport::SocketOptions socket;  // CURVE client keys for a learner that uses CURVE
  double poll_seconds = 0.5;
  // How long the learner may stay silent, once it has answered, before the
  // evaluator gives up (the run is over and its learner gone).
  std::chrono::seconds learner_gone_after{120};
  // Prometheus /metrics, /healthz (the loop turns; an evaluation may take
  // minutes) and /readyz (the run discovered) on this port; -1: none, 0: any
  // free port (logged as "metrics http://...").
  int metrics_port = -1;
  std::string metrics_host = "127.0.0.1";
  bool metrics_allow_remote = false;
  const StopFlag* stop = nullptr;
  std::ostream* log = nullptr;  // std::cerr when null
};

struct EvaluatorSummary {
  int evaluations = 0;
  std::uint64_t last_version = 0;
  double last_success_rate = 0.0;
};

// Throws std::runtime_error when the learner refuses it or answers with
// something invalid, std::invalid_argument for bad options.
EvaluatorSummary run_evaluator(const EvaluatorServiceOptions& options);

}  // namespace freefloat::services
