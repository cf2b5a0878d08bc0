// `freefloat actor`: one process of the actor fleet.
//
// Subscribes to the weights broadcast, then joins the learner (REQ, retried
// until it answers or `stop`) and receives the run's config, seed and
// current weights. Steps a Collector (E envs of the run's scenario, seed
// stream derive_seed(run seed, actor id)) acting with a policy::Policy built
// from the newest weights version it has (rebuilt only when a newer version
// arrives), and pushes TransitionBatches of `batch_transitions`. Frames wait
// in a bounded ring of `queue_frames`, and stepping waits while
// `window_frames` sealed frames are unacknowledged (the learner's acks ride
// on its weights broadcast), so the learner trains on fresh data; while the
// learner is away sends back
// off (10 ms doubling to 1 s) and, when the ring is full, the oldest frame is
// dropped and counted. Nothing grows without bound. With metrics_port set
// it serves its counters (env steps, episodes, batches sent and dropped,
// waits, weights version) and health and readiness.
#pragma once

#include "freefloat/services/cluster.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>

namespace freefloat::services {

struct ActorServiceOptions {
  ClusterAddresses learner;
  std::uint32_t actor_id = 0;
  int envs = 0;                        // 0: the run config's `envs`
  std::size_t batch_transitions = 64;  // small: with the window, the data lag (docs/protocol.md)
  std::size_t queue_frames = 64;
  // Ingest window: stepping waits while this many sealed frames are not yet
  // acknowledged by the learner (docs/protocol.md, "Ingest window"); 0 = off.
  std::uint64_t window_frames = 4;
  std::int64_t max_env_steps = 0;  // this actor's own limit; 0 = until stopped
  // Actors of the run (K): each does random_steps / K of the config's
  // uniform-random warm-up, so the fleet's total matches the config.
  int fleet_size = 1;
  // CURVE client keys (curve_client) for a learner that uses CURVE; applied
  // to all three sockets.
  transport::SocketOptions socket;
  double report_seconds = 5.0;  // log line interval
  // Prometheus /metrics, /healthz (the loop turns) and /readyz (joined, with
  // weights) on this port; -1: none, 0: any free port (docs/operations.md).
  int metrics_port = -1;
  std::string metrics_host = "127.0.0.1";
  bool metrics_allow_remote = false;
  // Called once the metrics server listens, with its URL (tests, tools).
  std::function<void(const std::string&)> on_metrics_url;
  const StopFlag* stop = nullptr;
  std::ostream* log = nullptr;  // std::cerr when null
};

struct ActorSummary {
  std::int64_t env_steps = 0;
  std::uint64_t batches_sent = 0;
  std::uint64_t batches_dropped = 0;
  // Loop turns spent waiting for the learner to take frames instead of
  // stepping (backpressure from its rate limiter; ~2 ms each).
  std::uint64_t backpressure_waits = 0;
  // Loop turns (~1 ms each) spent waiting for the learner to acknowledge
  // frames (the ingest window).
  std::uint64_t window_waits = 0;
  std::uint64_t weights_version = 0;   // newest version acted on
  std::uint64_t weight_updates = 0;    // policy rebuilds after the join
  std::int64_t episodes = 0;           // finished episodes
  std::int64_t episodes_diverged = 0;  // of those, cut short by a physics divergence
  // The training curriculum's level (scenario training_curriculum; 1 = none
  // or done) and how often it rose.
  double curriculum_level = 1.0;
  std::int64_t curriculum_raises = 0;
};

// Throws std::runtime_error for a learner that refuses the join (names the
// reason), std::invalid_argument for bad options.
ActorSummary run_actor(const ActorServiceOptions& options);

}  // namespace freefloat::services
