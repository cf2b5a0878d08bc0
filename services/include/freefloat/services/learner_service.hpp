// `freefloat learner`: the cluster's learner process.
//
// Binds ingest (PULL), broadcast (PUB) and requests (REP) plus a /metrics
// HTTP endpoint; every ingest frame is decoded and validated
// (transport::TransitionDecoder), rejects are counted by reason in
// freefloat_learner_frames_rejected_total{reason} and logged once per cause.
// Accepted transitions go into the replay; DDPG/TD3 updates are tied to the
// inserts by a learner::RateLimiter (updates_per_env_step, learning_starts),
// so results do not depend on how many actors feed it. New weights are
// published every `publish_every_updates` updates with a version that only
// grows; snapshots (+ snapshots/latest) every evaluation.every_env_steps env
// steps and at the end. Stops at the config's env-step / time budget or when
// `stop` turns true; then writes a final snapshot, a final checkpoint and
// summary.json.
//
// Also: RUN_DIR/episodes.jsonl (one line per finished actor episode,
// training::EpisodeLog), a checkpoint every checkpoint.every_seconds
// (training/checkpoint.hpp), and the newest evaluation the evaluator wrote to
// RUN_DIR/eval/ as freefloat_eval_* gauges in /metrics.
//
// Resume (`resume`): the newest checkpoint that verifies is loaded (a torn
// one is refused and the previous used); counters, weights version, networks,
// optimiser, normaliser, RNG streams and rate limiter continue, and the
// budgets count from the resumed totals (max_env_steps, max_minutes). Sockets bound
// to "tcp://HOST:*" reuse the ports in the old endpoints.json, so running
// actors reconnect on their own. Lost: the updates since that checkpoint,
// and the replay unless checkpoint.replay is on (then the learner warms up
// again on learning_starts fresh transitions).
//
// CURVE (`curve`): every socket is a CURVE server with that key pair, and a
// ZAP handler admits only the public keys in `curve_authorized`.
//
//   LearnerServiceOptions o{.config = cfg, .run_dir = "runs/r1"};
//   LearnerSummary s = run_learner(o);
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/training/train_config.hpp"

#include "freefloat/transport/curve.hpp"

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace freefloat::services {

struct LearnerServiceOptions {
  training::TrainConfig config;
  std::string run_dir;
  ClusterAddresses bind;  // "tcp://127.0.0.1:*" for ephemeral ports
  std::string metrics_host = "127.0.0.1";
  std::uint16_t metrics_port = 0;            // 0: ephemeral (see endpoints.json)
  bool allow_remote = false;                 // bind non-loopback addresses
  std::int64_t publish_every_updates = 100;  // weights broadcast interval, >= 1
  bool resume = false;                       // continue RUN_DIR from its newest checkpoint
  // Budgets of this invocation instead of the config's (which stays the
  // run's identity: config.yaml and its hash do not change). Both count the
  // whole run, resumed totals included: env steps of all runs, learner wall
  // time summed over runs (0 = unlimited).
  std::optional<std::int64_t> max_env_steps;
  std::optional<double> max_minutes;
  std::optional<transport::KeyPair> curve;    // learner's CURVE key pair
  std::vector<std::string> curve_authorized;  // admitted client public keys (Z85)
  // At the end of the run, with an evaluator attached (it joined), the
  // learner keeps answering requests until the evaluator has reported the
  // final snapshot, at most this long (0: do not wait).
  double final_evaluation_timeout_s = 600.0;
  // Actor ids the learner keeps state and metric series for. A batch from a
  // new id beyond it takes the place of the id silent longest if that one has
  // sent nothing for forget_actor_after_s, and is refused (counted)
  // otherwise: a peer cycling through ids cannot grow the learner's memory,
  // its broadcasts or its metrics without bound.
  int max_actors = 256;
  double forget_actor_after_s = 60.0;
  const StopFlag* stop = nullptr;
  std::ostream* log = nullptr;  // std::cerr when null
};

struct LearnerSummary {
  std::int64_t env_steps = 0;
  std::int64_t transitions = 0;
  std::int64_t frames_rejected = 0;
  std::int64_t batches_refused_too_many_actors = 0;
  std::int64_t updates = 0;
  std::uint64_t weights_version = 0;
  std::string final_snapshot;
  bool stopped_early = false;  // by `stop`, not a budget
  std::string final_checkpoint;
  std::uint32_t resumes = 0;  // how many times this run has been resumed
};

// Throws std::invalid_argument / common::ConfigError for a bad config or
// option, std::runtime_error when a socket cannot bind or the run dir cannot
// be written.
LearnerSummary run_learner(const LearnerServiceOptions& options);

}  // namespace freefloat::services
