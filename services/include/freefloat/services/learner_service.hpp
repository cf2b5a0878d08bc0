// `freefloat learner`: the cluster's learner process (issue 4).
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
// `stop` turns true; then writes a final snapshot and summary.json.
//
//   LearnerServiceOptions o{.config = cfg, .run_dir = "runs/r1"};
//   LearnerSummary s = run_learner(o);
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/training/train_config.hpp"

#include <cstdint>
#include <iosfwd>
#include <string>

namespace freefloat::services {

struct LearnerServiceOptions {
  training::TrainConfig config;
  std::string run_dir;
  ClusterAddresses bind;  // "tcp://127.0.0.1:*" for ephemeral ports
  std::string metrics_host = "127.0.0.1";
  std::uint16_t metrics_port = 0;            // 0: ephemeral (see endpoints.json)
  bool allow_remote = false;                 // bind non-loopback addresses
  std::int64_t publish_every_updates = 100;  // weights broadcast interval, >= 1
  const StopFlag* stop = nullptr;
  std::ostream* log = nullptr;  // std::cerr when null
};

struct LearnerSummary {
  std::int64_t env_steps = 0;
  std::int64_t transitions = 0;
  std::int64_t frames_rejected = 0;
  std::int64_t updates = 0;
  std::uint64_t weights_version = 0;
  std::string final_snapshot;
  bool stopped_early = false;  // by `stop`, not a budget
};

// Throws std::invalid_argument / common::ConfigError for a bad config or
// option, std::runtime_error when a socket cannot bind or the run dir cannot
// be written.
LearnerSummary run_learner(const LearnerServiceOptions& options);

}  // namespace freefloat::services
