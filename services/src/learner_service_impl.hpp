// The cluster's learner service, private to services/: the class that
// learner_service.cpp (construction, the main loop, the end of the run),
// learner_data.cpp (ingest and the weights broadcast) and
// learner_requests.cpp (the request socket) implement.
#pragma once

#include "freefloat/services/learner_service.hpp"

#include "evaluation_wire.hpp"
#include "run_evaluations.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/metrics/heartbeat.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/learner_loop.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <stdexcept>
#include <vector>

namespace freefloat::services::detail {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using transport::RejectReason;

inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct ActorState {
  Clock::time_point last_seen;
  std::uint64_t transitions = 0;
  std::uint64_t next_sequence = 0;
  std::uint64_t batches_lost = 0;
  metrics::Gauge* last_seen_gauge = nullptr;
  metrics::Counter* transitions_counter = nullptr;
  metrics::Counter* diverged_counter = nullptr;
};

// Bind addresses of this invocation: a resumed run's "tcp://HOST:*" sockets
// reuse the ports its previous learner bound (endpoints.json), so running
// actors reconnect on their own.
struct BindPlan {
  ClusterAddresses bind;
  std::uint16_t metrics_port = 0;
};

BindPlan plan_binds(const LearnerServiceOptions& o);
transport::SocketOptions socket_options(const LearnerServiceOptions& o);
transport::SocketOptions ingest_socket_options(const LearnerServiceOptions& o,
                                               std::size_t max_frame_bytes);
transport::SocketOptions broadcast_socket_options(const LearnerServiceOptions& o);

// At most kLinesPerWindow log lines per 10 s for one kind of event (a peer
// re-joining in a loop must not flood the log); the rest are counted and
// named in the next line that is written.
class LogRateLimit {
 public:
  // Whether to write a line now; `skipped` is set to the lines held back
  // since the last one written (then reset).
  bool allow(std::int64_t& skipped) {
    if (seconds_since(window_start_) >= 10.0) {
      window_start_ = Clock::now();
      lines_ = 0;
    }
    if (lines_ >= kLinesPerWindow) {
      ++held_back_;
      return false;
    }
    ++lines_;
    skipped = held_back_;
    held_back_ = 0;
    return true;
  }

 private:
  static constexpr int kLinesPerWindow = 10;
  Clock::time_point window_start_ = Clock::now();
  int lines_ = 0;
  std::int64_t held_back_ = 0;
};

// The cluster's learner: sockets and their messages around a
// training::LearnerLoop (which holds replay, updates, versions, snapshots,
// checkpoints, budgets and the learner's metrics).
class LearnerService {
 public:
  explicit LearnerService(const LearnerServiceOptions& o);
  LearnerSummary run();

 private:
  int ingest_round();  // frames read
  void count_ingest_connections();
  void accept_batch();
  // The sender's entry, or null when the id table is full (counted).
  ActorState* admit(const proto::TransitionBatch& batch);
  bool make_room(std::uint32_t newcomer);
  void forget(std::map<std::uint32_t, ActorState>::iterator actor);
  void publish(const policy::PolicySnapshot& snapshot, std::uint64_t version);
  void broadcast_weights();
  void handle(std::string_view frame, std::string& out);
  void answer_join(const proto::JoinRequest& join, bool discovery);
  void answer_status();
  void answer_snapshot(const proto::SnapshotRequest& request);
  void answer_evaluation(const proto::EvaluationReport& report);
  void await_final_evaluation(std::uint64_t final_version);
  void refresh_gauges();
  void say_started() const;
  static constexpr double kHealthyWithin = 30.0;  // s

  const LearnerServiceOptions& o_;
  std::ostream& log_;
  const training::TrainConfig& config_;
  const envs::Env env_;  // only for what the snapshots record (model, observation names)
  training::LearnerLoop loop_;
  const std::uint64_t hash_;
  const BindPlan plan_;
  // What a legal batch of this run is (also sizes the ingest socket's frame limit).
  const transport::Expectations want_;
  transport::Context context_;
  // Before any socket binds: libzmq consults ZAP only if a handler is there.
  std::optional<transport::ZapHandler> zap_;
  transport::PullReceiver ingest_;
  transport::Publisher broadcast_;
  transport::ReplyServer requests_;
  metrics::MetricsRegistry& m_;
  metrics::Counter& m_frames_;
  metrics::Gauge& m_actors_;
  metrics::Counter& m_joins_;
  metrics::Counter& m_lost_;
  metrics::Counter& m_zap_denied_;
  std::array<metrics::Counter*, transport::kRejectReasonCount> m_rejected_{};
  metrics::Counter& m_evaluations_;
  metrics::Counter& m_actors_refused_;
  metrics::Counter& m_actors_forgotten_;
  metrics::Counter& m_ingest_accepted_;
  metrics::Counter& m_ingest_closed_;
  transport::ConnectionCounts ingest_connections_seen_;
  EvaluationGauges eval_;
  bool evaluator_attached_ = false;
  // What /readyz reads from the server's thread (set by refresh_gauges).
  std::atomic<int> live_actors_{0};
  std::atomic<std::int64_t> replay_size_{0};
  const std::int64_t replay_needed_ = config_.learning_starts;
  // The main loop's last round, read by /healthz's thread.
  metrics::Heartbeat heartbeat_;
  std::uint64_t best_version_ = 0;
  std::optional<metrics::MetricsHttpServer> http_;
  transport::TransitionDecoder decoder_;
  transport::RejectCounter rejects_;
  std::map<std::uint32_t, ActorState> actors_;
  proto::PolicyWeights weights_msg_;
  std::string weights_frame_;  // the newest PolicyWeights frame (also for joins)
  // Random per process (docs/protocol.md, PolicyWeights.learner_instance).
  const std::uint64_t instance_;
  const std::string config_yaml_;
  const Clock::time_point start_ = Clock::now();
  // Ingest window (proto PolicyWeights.ingested): every broadcast carries,
  // per actor, the sequence after the newest frame ingested; when those acks
  // change the current weights go out again (at most every kAckInterval), so
  // an actor waiting on its window hears within milliseconds.
  static constexpr double kAckInterval = 0.005;  // s
  bool acks_changed_ = false;
  Clock::time_point last_broadcast_ = Clock::now();
  LogRateLimit join_lines_;
  LogRateLimit refused_actor_lines_, forgotten_actor_lines_;
  std::uint64_t zap_denied_seen_ = 0;
  proto::Request request_;
  proto::Reply reply_;
};

}  // namespace freefloat::services::detail
