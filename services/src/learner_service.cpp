#include "learner_service_impl.hpp"

namespace freefloat::services {
namespace detail {

namespace {

// "tcp://127.0.0.1:*" -> the same host with the port the previous learner of
// this run bound (from its endpoints.json), so actors find the resumed one.
std::string reuse_port(const std::string& bind, const std::string& previous) {
  if (!bind.ends_with(":*")) return bind;
  const auto colon = previous.rfind(':');
  if (colon == std::string::npos) return bind;
  return bind.substr(0, bind.size() - 1) + previous.substr(colon + 1);
}

}  // namespace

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
// A frame above max_frame_bytes closes its sender's connection in libzmq
// (counted: freefloat_learner_ingest_connections_closed_total), so a peer can
// make the learner hold at most recv_hwm such frames.
transport::SocketOptions ingest_socket_options(const LearnerServiceOptions& o,
                                               std::size_t max_frame_bytes) {
  transport::SocketOptions sock = socket_options(o);
  sock.recv_hwm = 8;
  sock.kernel_recv_buffer = 256 * 1024;  // SO_RCVBUF, bytes: bounded in bytes too
  sock.max_message_bytes = static_cast<std::int64_t>(max_frame_bytes);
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

namespace {

// Twice the largest legal batch: room for any actor's frame, nothing a
// thousand times larger.
transport::Expectations ingest_expectations(std::string run_id, std::uint64_t config_hash,
                                            const envs::Env& env) {
  transport::Expectations want{.run_id = std::move(run_id),
                               .config_hash = config_hash,
                               .obs_dim = static_cast<std::uint32_t>(env.observation_size()),
                               .act_dim = static_cast<std::uint32_t>(env.action_size())};
  want.max_transitions = transport::kMaxBatchTransitions;
  want.max_frame_bytes =
      2 * transport::largest_batch_frame_bytes(want, transport::kMaxBatchTransitions);
  return want;
}

const LearnerServiceOptions& checked(const LearnerServiceOptions& o) {
  if (o.max_actors < 1)
    throw std::invalid_argument("max_actors must be >= 1, got " + std::to_string(o.max_actors));
  if (!(o.forget_actor_after_s > 0.0))
    throw std::invalid_argument("forget_actor_after_s must be > 0 s, got " +
                                std::to_string(o.forget_actor_after_s));
  return o;
}

}  // namespace

LearnerService::LearnerService(const LearnerServiceOptions& o)
    : o_(checked(o)),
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
      want_(ingest_expectations(loop_.run_id(), hash_, env_)),
      zap_(o.curve
               ? std::optional<transport::ZapHandler>(std::in_place, context_, o.curve_authorized)
               : std::nullopt),
      ingest_(context_, plan_.bind.ingest, ingest_socket_options(o, want_.max_frame_bytes)),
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
      m_actors_refused_(
          m_.counter("freefloat_learner_batches_refused_too_many_actors_total",
                     "Batches refused because max_actors ids are known and none is silent.")),
      m_actors_forgotten_(
          m_.counter("freefloat_learner_actors_forgotten_total",
                     "Silent actors whose state and series made room for a new id (max_actors).")),
      m_ingest_accepted_(m_.counter("freefloat_learner_ingest_connections_accepted_total",
                                    "Connections the ingest socket accepted.")),
      m_ingest_closed_(m_.counter(
          "freefloat_learner_ingest_connections_closed_total",
          "Ingest connections closed: peers that left, or sent a frame above the size limit.")),
      eval_(m_),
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
  http_opts.unhealthy = [this] { return heartbeat_.stalled(kHealthyWithin, "the learner's loop"); };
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
    heartbeat_.beat();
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
    heartbeat_.beat();
  }
  const training::LearnerLoopSummary s = loop_.finish(stopped_early, [this] {
    return nlohmann::json{{"frames_rejected", rejects_.total()},
                          {"rejected_by_reason", rejects_.summary()},
                          {"eval_policy_version", eval_.version_seen()}}
        .dump();
  });
  const training::LearnerLoopCounters& k = s.counters;
  await_final_evaluation(k.latest_snapshot_version);
  const auto refused = static_cast<std::int64_t>(m_actors_refused_.value());
  log_ << "[learner] stopped: " << k.env_steps << " env steps, " << k.transitions
       << " transitions, rejected " << rejects_.summary();
  if (refused > 0) log_ << ", " << refused << " batches refused (more than max_actors ids)";
  log_ << ", " << k.updates << " updates, weights version " << k.weights_version << "\n"
       << std::flush;
  LearnerSummary summary;
  summary.env_steps = k.env_steps;
  summary.transitions = k.transitions;
  summary.frames_rejected = static_cast<std::int64_t>(rejects_.total());
  summary.batches_refused_too_many_actors = refused;
  summary.updates = k.updates;
  summary.weights_version = k.weights_version;
  summary.final_snapshot = s.final_snapshot;
  summary.final_checkpoint = s.final_checkpoint;
  summary.resumes = k.resumes;
  summary.stopped_early = stopped_early;
  return summary;
}

}  // namespace detail

LearnerSummary run_learner(const LearnerServiceOptions& options) {
  detail::LearnerService service(options);
  return service.run();
}

}  // namespace freefloat::services
