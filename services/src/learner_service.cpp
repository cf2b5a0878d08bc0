#include "freefloat/services/learner_service.hpp"

#include "evaluation_wire.hpp"
#include "run_evaluations.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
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

namespace freefloat::services {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using transport::RejectReason;

double seconds_since(Clock::time_point t) {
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

// "tcp://127.0.0.1:*" -> the same host with the port the previous learner of
// this run bound (from its endpoints.json), so actors find the resumed one.
std::string reuse_port(const std::string& bind, const std::string& previous) {
  if (!bind.ends_with(":*")) return bind;
  const auto colon = previous.rfind(':');
  if (colon == std::string::npos) return bind;
  return bind.substr(0, bind.size() - 1) + previous.substr(colon + 1);
}

// Bind addresses of this invocation: a resumed run's "tcp://HOST:*" sockets
// reuse the ports its previous learner bound (endpoints.json), so running
// actors reconnect on their own.
struct BindPlan {
  ClusterAddresses bind;
  std::uint16_t metrics_port = 0;
};

BindPlan plan_binds(const LearnerServiceOptions& o) {
  BindPlan plan{o.bind, o.metrics_port};
  std::error_code ec;
  if (!o.resume || !fs::exists(fs::path(o.run_dir) / "endpoints.json", ec)) return plan;
  const LearnerEndpoints old = read_endpoints(o.run_dir);
  plan.bind.ingest = reuse_port(plan.bind.ingest, old.addresses.ingest);
  plan.bind.broadcast = reuse_port(plan.bind.broadcast, old.addresses.broadcast);
  plan.bind.requests = reuse_port(plan.bind.requests, old.addresses.requests);
  if (plan.metrics_port == 0) {
    const auto colon = old.metrics_url.rfind(':');
    try {
      if (colon != std::string::npos)
        plan.metrics_port =
            static_cast<std::uint16_t>(std::stoul(old.metrics_url.substr(colon + 1)));
    } catch (const std::exception&) {
      // an unreadable old URL: a fresh ephemeral port
    }
  }
  return plan;
}

transport::SocketOptions socket_options(const LearnerServiceOptions& o) {
  transport::SocketOptions sock;
  // With CURVE every peer must hold an admitted key, so remote binds are
  // allowed; without it the sockets stay on loopback unless --allow-remote.
  sock.allow_remote = o.allow_remote || o.curve.has_value();
  if (o.curve) sock.curve_server = transport::CurveServerKeys{*o.curve};
  return sock;
}

// Few frames queued per actor in libzmq: a rate-limited learner leaves the
// rest in the actors' bounded rings, which then wait (actor_service.cpp),
// instead of thousands of frames piling up here, old and unbounded in bytes.
transport::SocketOptions ingest_socket_options(const LearnerServiceOptions& o) {
  transport::SocketOptions sock = socket_options(o);
  sock.recv_hwm = 8;
  sock.kernel_recv_buffer = 256 * 1024;  // SO_RCVBUF, bytes: bounded in bytes too
  return sock;
}

// Each weights frame is whole and supersedes the ones before it: a
// subscriber that falls behind needs the newest, not a queue of 1 000 old
// ones (libzmq's default) held in the learner's memory.
transport::SocketOptions broadcast_socket_options(const LearnerServiceOptions& o) {
  transport::SocketOptions sock = socket_options(o);
  sock.send_hwm = 4;
  return sock;
}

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
  void accept_batch();
  ActorState& actor_state(const proto::TransitionBatch& batch);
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
  void heartbeat() {
    heartbeat_ms_.store(
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now().time_since_epoch())
            .count());
  }
  double seconds_since_heartbeat() const {
    const auto now =
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now().time_since_epoch());
    return 1e-3 * static_cast<double>(now.count() - heartbeat_ms_.load());
  }
  static constexpr double kHealthyWithin = 30.0;  // s

  const LearnerServiceOptions& o_;
  std::ostream& log_;
  const training::TrainConfig& config_;
  const envs::Env env_;  // only for what the snapshots record (model, observation names)
  training::LearnerLoop loop_;
  const std::uint64_t hash_;
  const BindPlan plan_;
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
  EvaluationGauges eval_;
  bool evaluator_attached_ = false;
  // What /readyz reads from the server's thread (set by refresh_gauges).
  std::atomic<int> live_actors_{0};
  std::atomic<std::int64_t> replay_size_{0};
  const std::int64_t replay_needed_ = config_.learning_starts;
  // The main loop's last round (steady clock, ms), read by /healthz's thread.
  std::atomic<std::int64_t> heartbeat_ms_{
      std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now().time_since_epoch())
          .count()};
  std::uint64_t best_version_ = 0;
  std::optional<metrics::MetricsHttpServer> http_;
  transport::Expectations want_;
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
  std::uint64_t zap_denied_seen_ = 0;
  proto::Request request_;
  proto::Reply reply_;
};

LearnerService::LearnerService(const LearnerServiceOptions& o)
    : o_(o),
      log_(o.log ? *o.log : std::cerr),
      config_(o.config),
      env_(o.config.scenario),
      loop_(o.config,
            {.run_dir = o.run_dir,
             .resume = o.resume,
             .max_env_steps = o.max_env_steps,
             .max_minutes = o.max_minutes,
             .publish_every_updates = o.publish_every_updates,
             .log = &log_,
             .log_tag = "[learner]"},
            env_.model(), env_.observation_layout()),
      hash_(wire_config_hash(o.config)),
      plan_(plan_binds(o)),
      zap_(o.curve
               ? std::optional<transport::ZapHandler>(std::in_place, context_, o.curve_authorized)
               : std::nullopt),
      ingest_(context_, plan_.bind.ingest, ingest_socket_options(o)),
      broadcast_(context_, plan_.bind.broadcast, broadcast_socket_options(o)),
      requests_(context_, plan_.bind.requests, socket_options(o)),
      m_(loop_.metrics()),
      m_frames_(m_.counter("freefloat_learner_frames_received_total", "Frames read at ingest.")),
      m_actors_(m_.gauge("freefloat_learner_actors", "Actors seen in the last 10 s.")),
      m_joins_(m_.counter("freefloat_learner_joins_total",
                          "Join requests answered (the log shows at most 10 per 10 s).")),
      m_lost_(m_.counter("freefloat_learner_batches_lost_total",
                         "Gaps in actors' batch sequence numbers (dropped on the way).")),
      m_zap_denied_(m_.counter("freefloat_learner_curve_denied_total",
                               "CURVE handshakes refused by the ZAP allow-list.")),
      m_evaluations_(m_.counter("freefloat_learner_evaluations_total",
                                "Evaluations the evaluator reported and the run recorded.")),
      eval_(m_),
      want_{.run_id = loop_.run_id(),
            .config_hash = hash_,
            .obs_dim = static_cast<std::uint32_t>(env_.observation_size()),
            .act_dim = static_cast<std::uint32_t>(env_.action_size())},
      decoder_(want_),
      instance_(common::derive_seed(
          static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()),
          static_cast<std::uint64_t>(::getpid()))),
      config_yaml_(training::to_yaml(o.config)) {
  for (std::size_t i = 0; i < transport::kRejectReasonCount; ++i) {
    m_rejected_[i] = &m_.counter(
        "freefloat_learner_frames_rejected_total", "Ingest frames refused, by reason.",
        {{"reason", std::string(transport::reason_label(static_cast<RejectReason>(i)))}});
  }
  metrics::MetricsServerOptions http_opts;
  http_opts.host = o.metrics_host;
  http_opts.port = plan_.metrics_port;
  http_opts.allow_remote = o.allow_remote;
  // /healthz: the main loop goes round every few milliseconds; a learner
  // stuck for half a minute (a hung disk, a deadlock) is not healthy.
  http_opts.unhealthy = [this] {
    const double quiet = seconds_since_heartbeat();
    return quiet > kHealthyWithin ? "the learner's loop has not run for " +
                                        std::to_string(static_cast<int>(quiet)) + " s"
                                  : std::string();
  };
  // /readyz: learning has begun (replay holds learning_starts decisions'
  // worth) and at least one actor sent data in the last 10 s.
  http_opts.not_ready = [this] {
    std::string waits;
    const std::int64_t have = replay_size_.load(), need = replay_needed_;
    if (have < need) {
      waits = "replay " + std::to_string(have) + " of the " + std::to_string(need) +
              " transitions learning starts at";
    }
    if (live_actors_.load() == 0) waits += (waits.empty() ? "" : "; ") + std::string("no actor");
    return waits;
  };
  http_.emplace(m_, http_opts);
  eval_.load_newest(o.run_dir);
  loop_.on_publish = [this](const policy::PolicySnapshot& s, std::uint64_t v) { publish(s, v); };
}

void LearnerService::say_started() const {
  write_endpoints(o_.run_dir,
                  {.addresses = {ingest_.endpoint(), broadcast_.endpoint(), requests_.endpoint()},
                   .metrics_url = http_->url(),
                   .pid = static_cast<int>(::getpid())});
  log_ << "[learner] run " << loop_.run_id() << " (" << config_.scenario.name << ", "
       << env_.observation_size() << " obs, " << env_.action_size() << " actions): ingest "
       << ingest_.endpoint() << ", broadcast " << broadcast_.endpoint() << ", requests "
       << requests_.endpoint() << ", metrics " << http_->url()
       << (o_.curve
               ? ", CURVE on (" + std::to_string(o_.curve_authorized.size()) + " keys admitted)"
               : std::string(", no CURVE"))
       << "\n"
       << std::flush;
}

void LearnerService::publish(const policy::PolicySnapshot& snapshot, std::uint64_t version) {
  *weights_msg_.mutable_header() = transport::make_header(loop_.run_id(), hash_);
  weights_msg_.set_version(version);
  weights_msg_.set_learner_instance(instance_);
  *weights_msg_.mutable_policy() = to_wire(snapshot);
  broadcast_weights();
}

void LearnerService::broadcast_weights() {
  weights_msg_.clear_ingested();
  for (const auto& [id, a] : actors_) {
    proto::IngestAck* ack = weights_msg_.add_ingested();
    ack->set_actor_id(id);
    ack->set_next_sequence(a.next_sequence);
  }
  transport::encode(weights_msg_, weights_frame_);
  broadcast_.publish(weights_frame_);
  acks_changed_ = false;
  last_broadcast_ = Clock::now();
}

// Only while the rate limiter takes data: a learner that is behind leaves
// frames in the (bounded) socket queues and the actors' own queues absorb
// (and count) the excess.
int LearnerService::ingest_round() {
  int read = 0;
  for (; read < 64 && loop_.can_insert(); ++read) {
    const auto frame = ingest_.receive(std::chrono::milliseconds(0));
    if (!frame) break;
    m_frames_.inc();
    const transport::Status s = decoder_.decode(*frame);
    if (!s) {
      m_rejected_[static_cast<std::size_t>(s.reason())]->inc();
      if (rejects_.record(s.reason())) {
        log_ << "[learner] refused an ingest frame (" << transport::reason_label(s.reason())
             << "): " << s.detail() << " (further ones of this kind are only counted)\n"
             << std::flush;
      }
      continue;
    }
    accept_batch();
  }
  return read;
}

void LearnerService::accept_batch() {
  const proto::TransitionBatch& b = decoder_.batch();
  loop_.note_acting_version(b.policy_version());
  const auto n = static_cast<Eigen::Index>(decoder_.size());
  loop_.observe(Eigen::Map<const Eigen::MatrixXf>(b.obs().data(), env_.observation_size(), n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    loop_.insert(decoder_.obs(k).data(), decoder_.action(k).data(), decoder_.reward(k),
                 decoder_.next_obs(k).data(), decoder_.discount(k));
  }
  loop_.add_env_steps(static_cast<std::int64_t>(b.env_steps()));
  std::int64_t diverged = 0;
  for (const auto& e : b.episodes()) {
    diverged += e.diverged() ? 1 : 0;
    loop_.episode_end({.actor = b.actor_id(),
                       .episode_return = e.episode_return(),
                       .length = static_cast<int>(e.length()),
                       .success = e.success(),
                       .capture_avoid = e.capture_avoid(),
                       .min_d = e.min_distance_m(),
                       .min_theta_deg = e.min_orientation_deg(),
                       .diverged = e.diverged()});
  }
  if (b.episodes_size() > 0) loop_.flush_episodes();
  ActorState& a = actor_state(b);
  a.last_seen = Clock::now();
  a.transitions += static_cast<std::uint64_t>(n);
  a.last_seen_gauge->set(
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  a.transitions_counter->inc(static_cast<double>(n));
  a.diverged_counter->inc(static_cast<double>(diverged));
  acks_changed_ = true;
}

// The sender's entry (created with its metric series on its first batch),
// with its sequence gap counted.
ActorState& LearnerService::actor_state(const proto::TransitionBatch& b) {
  auto [it, fresh] = actors_.try_emplace(b.actor_id());
  ActorState& a = it->second;
  if (fresh) {
    const metrics::Labels labels{{"actor", std::to_string(b.actor_id())}};
    a.last_seen_gauge = &m_.gauge("freefloat_learner_actor_last_seen_timestamp_seconds",
                                  "Unix time of the last accepted batch from each actor.", labels);
    a.transitions_counter = &m_.counter("freefloat_learner_actor_transitions_total",
                                        "Transitions accepted from each actor.", labels);
    a.diverged_counter =
        &m_.counter("freefloat_learner_actor_episodes_diverged_total",
                    "Episodes each actor's envs cut short because the physics ran away.", labels);
    log_ << "[learner] actor " << b.actor_id() << " is sending (sequence " << b.sequence() << ")\n"
         << std::flush;
  } else if (b.sequence() > a.next_sequence) {
    a.batches_lost += b.sequence() - a.next_sequence;
    m_lost_.inc(static_cast<double>(b.sequence() - a.next_sequence));
  }
  // A restarted actor starts again at 0: not a gap.
  a.next_sequence = b.sequence() + 1;
  return a;
}

void LearnerService::handle(std::string_view frame, std::string& out) {
  reply_.Clear();
  *reply_.mutable_header() = transport::make_header(loop_.run_id(), hash_);
  const transport::Status s = transport::decode_request(frame, want_, request_);
  // A discovery join (dims and hash 0) asks for the run's config; it has
  // passed checksum, parsing and header checks. The actor then joins again
  // with its dims and hash, checked strictly.
  const bool discovery = !s && s.reason() == RejectReason::kShape && request_.has_join() &&
                         request_.join().obs_dim() == 0 && request_.join().act_dim() == 0 &&
                         request_.join().config_hash() == 0;
  if (!s && !discovery) {
    auto* e = reply_.mutable_error();
    e->set_code(s.reason() == RejectReason::kConfigHash || s.reason() == RejectReason::kShape
                    ? proto::ERROR_CONFIG_MISMATCH
                : s.reason() == RejectReason::kRunId ? proto::ERROR_WRONG_RUN
                                                     : proto::ERROR_BAD_REQUEST);
    e->set_message("learner refused the request (" +
                   std::string(transport::reason_label(s.reason())) + "): " + s.detail());
  } else if (request_.has_join()) {
    answer_join(request_.join(), discovery);
  } else if (request_.has_status()) {
    answer_status();
  } else if (request_.has_snapshot() && request_.snapshot().best()) {
    answer_best_snapshot(request_.snapshot(), o_.run_dir, reply_);
  } else if (request_.has_snapshot()) {
    answer_snapshot(request_.snapshot());
  } else if (request_.has_evaluation()) {
    answer_evaluation(request_.evaluation());
  }
  transport::encode(reply_, out);
}

void LearnerService::answer_join(const proto::JoinRequest& join, bool discovery) {
  const training::LearnerLoopCounters k = loop_.counters();
  auto* j = reply_.mutable_join();
  *j->mutable_weights() = weights_msg_;
  j->set_run_id(loop_.run_id());
  j->set_config_yaml(config_yaml_);
  j->set_config_hash(hash_);
  j->set_run_seed(config_.seed);
  j->set_env_steps(static_cast<std::uint64_t>(k.env_steps));
  if (discovery) {
    if (join.evaluator() && !evaluator_attached_) {
      evaluator_attached_ = true;
      log_ << "[learner] an evaluator is attached (pid " << join.pid() << ")\n" << std::flush;
    }
    return;
  }
  m_joins_.inc();
  std::int64_t not_logged = 0;
  if (!join_lines_.allow(not_logged)) return;
  log_ << "[learner] actor " << join.actor_id() << " joined (pid " << join.pid()
       << "), weights version " << k.weights_version;
  if (not_logged > 0) {
    log_ << " (" << not_logged << " earlier joins not logged, "
         << "freefloat_learner_joins_total counts them all)";
  }
  log_ << "\n" << std::flush;
}

void LearnerService::answer_status() {
  const training::LearnerLoopCounters k = loop_.counters();
  auto* st = reply_.mutable_status();
  st->set_env_steps(static_cast<std::uint64_t>(k.env_steps));
  st->set_transitions_received(static_cast<std::uint64_t>(k.transitions));
  st->set_transitions_rejected(rejects_.total());
  st->set_updates(static_cast<std::uint64_t>(k.updates));
  st->set_episodes(static_cast<std::uint64_t>(k.episodes));
  st->set_episodes_diverged(static_cast<std::uint64_t>(k.episodes_diverged));
  st->set_replay_size(static_cast<std::uint64_t>(loop_.replay().size()));
  st->set_replay_capacity(static_cast<std::uint64_t>(loop_.replay().capacity()));
  st->set_weights_version(k.weights_version);
  st->set_latest_snapshot_version(k.latest_snapshot_version);
  st->set_uptime_seconds(seconds_since(start_));
  st->set_resumes(k.resumes);
  st->set_eval_policy_version(eval_.version_seen());
  st->set_eval_success_rate(eval_.success());
  st->set_recent_success_rate(loop_.recent_success_rate());
  st->set_update_busy_ratio(loop_.busy_ratio());
  for (const auto& [id, a] : actors_) {
    auto* as = st->add_actors();
    as->set_actor_id(id);
    as->set_last_seen_seconds_ago(seconds_since(a.last_seen));
    as->set_transitions(a.transitions);
    as->set_batches_lost(a.batches_lost);
  }
}

void LearnerService::answer_snapshot(const proto::SnapshotRequest& request) {
  const std::uint64_t latest = loop_.counters().latest_snapshot_version;
  const std::uint64_t v = request.version();
  const fs::path dir = fs::path(o_.run_dir) / "snapshots";
  const fs::path file = v == 0 ? dir / "latest" : dir / ("policy-" + std::to_string(v) + ".pb");
  std::error_code ec;
  if (latest == 0 || !fs::exists(file, ec)) {
    auto* e = reply_.mutable_error();
    e->set_code(proto::ERROR_NOT_FOUND);
    e->set_message(v == 0 ? "no snapshot written yet"
                          : "snapshot version " + std::to_string(v) + " not found (latest is " +
                                std::to_string(latest) + ")");
    return;
  }
  auto* sr = reply_.mutable_snapshot();
  sr->set_snapshot_file(common::read_file(file.string()));
  sr->set_version(v == 0 ? latest : v);
}

// An evaluation from the evaluator: recorded in the run directory by the
// loop (eval/, snapshots/best, metrics.jsonl), once per version.
void LearnerService::answer_evaluation(const proto::EvaluationReport& report) {
  const std::uint64_t v = report.policy_version();
  const std::string name = "policy-" + std::to_string(v);
  const fs::path recorded = fs::path(o_.run_dir) / "eval" / (name + ".json");
  std::error_code ec;
  if (fs::exists(recorded, ec)) {  // a retried report whose reply was lost
    auto* ack = reply_.mutable_evaluation();
    ack->set_already_recorded(true);
    ack->set_best_version(best_version_);
    ack->set_evaluated_version(eval_.version_seen());
    return;
  }
  const fs::path file = fs::path(o_.run_dir) / "snapshots" / (name + ".pb");
  policy::PolicySnapshot snapshot;
  try {
    snapshot = policy::load_snapshot(file.string());
  } catch (const std::exception& e) {
    reply_.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
    reply_.mutable_error()->set_message("an evaluation of snapshot version " + std::to_string(v) +
                                        ", which this run cannot read: " + e.what());
    return;
  }
  try {
    const evaluator::EvalSummary eval = evaluation_from_wire(report.summary());
    const training::BestUpdate best = loop_.record_evaluation(snapshot, eval);
    if (!best.replaced_invalid.empty()) log_ << "[learner] " << best.replaced_invalid << "\n";
    best_version_ = best.best_version;
    eval_.record(v, eval);
    m_evaluations_.inc();
    auto* ack = reply_.mutable_evaluation();
    ack->set_is_best(best.is_best);
    ack->set_best_version(best.best_version);
    ack->set_evaluated_version(eval_.version_seen());
  } catch (const std::exception& e) {
    reply_.mutable_error()->set_code(proto::ERROR_INTERNAL);
    reply_.mutable_error()->set_message("the evaluation of policy " + std::to_string(v) +
                                        " could not be recorded: " + e.what());
    log_ << "[learner] " << reply_.error().message() << "\n" << std::flush;
  }
}

// The run is over; an attached evaluator still scores the final snapshot,
// which it pulls from this learner: answer requests until it has reported
// that version, or the timeout.
void LearnerService::await_final_evaluation(std::uint64_t final_version) {
  if (!evaluator_attached_ || !(o_.final_evaluation_timeout_s > 0)) return;
  if (eval_.version_seen() >= final_version) return;
  log_ << "[learner] waiting for the evaluator's score of the final snapshot (version "
       << final_version << ", at most " << o_.final_evaluation_timeout_s << " s)\n"
       << std::flush;
  const auto start = Clock::now();
  // An evaluator polls the status twice a second while it lives: a silent
  // request socket means it has gone (stopped with the learner, say).
  auto last_request = Clock::now();
  constexpr double kEvaluatorGoneAfter = 10.0;  // s
  while (eval_.version_seen() < final_version &&
         seconds_since(start) < o_.final_evaluation_timeout_s &&
         seconds_since(last_request) < kEvaluatorGoneAfter) {
    if (requests_.serve_once([this](std::string_view f, std::string& out) { handle(f, out); },
                             std::chrono::milliseconds(50))) {
      last_request = Clock::now();
    }
    heartbeat();
  }
  if (eval_.version_seen() < final_version) {
    log_ << "[learner] the final snapshot was not evaluated ("
         << (seconds_since(last_request) >= kEvaluatorGoneAfter
                 ? "the evaluator stopped asking"
                 : "not within " + std::to_string(static_cast<int>(o_.final_evaluation_timeout_s)) +
                       " s")
         << "); RUN_DIR/snapshots/latest has it\n"
         << std::flush;
  }
}

void LearnerService::refresh_gauges() {
  if (zap_ && zap_->denied() > zap_denied_seen_) {
    m_zap_denied_.inc(static_cast<double>(zap_->denied() - zap_denied_seen_));
    zap_denied_seen_ = zap_->denied();
  }
  int live = 0;
  for (const auto& [id, a] : actors_) live += seconds_since(a.last_seen) < 10.0 ? 1 : 0;
  m_actors_.set(live);
  live_actors_.store(live);
  replay_size_.store(static_cast<std::int64_t>(loop_.replay().size()));
}

LearnerSummary LearnerService::run() {
  say_started();
  loop_.start();  // the first version, so joins never wait
  bool stopped_early = false;
  while (true) {
    if (o_.stop && o_.stop->load()) {
      stopped_early = true;
      break;
    }
    if (loop_.budget_reached()) break;
    const int frames = ingest_round();
    if (acks_changed_ && seconds_since(last_broadcast_) >= kAckInterval) broadcast_weights();
    // Updates, bounded per round so requests and ingest stay responsive.
    const int updates = loop_.run_updates(std::chrono::milliseconds(20));
    loop_.tick();
    const bool busy = updates > 0 || frames > 0;
    requests_.serve_once([this](std::string_view f, std::string& out) { handle(f, out); },
                         std::chrono::milliseconds(busy ? 0 : 2));
    refresh_gauges();
    heartbeat();
  }
  const training::LearnerLoopSummary s = loop_.finish(stopped_early, [this] {
    return nlohmann::json{{"frames_rejected", rejects_.total()},
                          {"rejected_by_reason", rejects_.summary()},
                          {"eval_policy_version", eval_.version_seen()}}
        .dump();
  });
  const training::LearnerLoopCounters& k = s.counters;
  await_final_evaluation(k.latest_snapshot_version);
  log_ << "[learner] stopped: " << k.env_steps << " env steps, " << k.transitions
       << " transitions, rejected " << rejects_.summary() << ", " << k.updates
       << " updates, weights version " << k.weights_version << "\n"
       << std::flush;
  LearnerSummary summary;
  summary.env_steps = k.env_steps;
  summary.transitions = k.transitions;
  summary.frames_rejected = static_cast<std::int64_t>(rejects_.total());
  summary.updates = k.updates;
  summary.weights_version = k.weights_version;
  summary.final_snapshot = s.final_snapshot;
  summary.final_checkpoint = s.final_checkpoint;
  summary.resumes = k.resumes;
  summary.stopped_early = stopped_early;
  return summary;
}

}  // namespace

LearnerSummary run_learner(const LearnerServiceOptions& options) {
  LearnerService service(options);
  return service.run();
}

}  // namespace freefloat::services
