#include "freefloat/services/learner_service.hpp"

#include "run_dir_scan.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/learner/rate_limiter.hpp"
#include "freefloat/learner/replay.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"
#include "freefloat/transport/metrics.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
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
  transport::Gauge* last_seen_gauge = nullptr;
  transport::Counter* transitions_counter = nullptr;
  transport::Counter* diverged_counter = nullptr;
};

// "tcp://127.0.0.1:*" -> the same host with the port the previous learner of
// this run bound (from its endpoints.json), so actors find the resumed one.
std::string reuse_port(const std::string& bind, const std::string& previous) {
  if (!bind.ends_with(":*")) return bind;
  const auto colon = previous.rfind(':');
  if (colon == std::string::npos) return bind;
  return bind.substr(0, bind.size() - 1) + previous.substr(colon + 1);
}

// A snapshot request for the run's best (snapshots/best, kept by the
// evaluator): the file and its version, or why not. The version comes from
// the file itself, not best.json, which the evaluator writes just after it.
void answer_best_snapshot(const proto::SnapshotRequest& request, const std::string& run_dir,
                          proto::Reply& reply) {
  if (request.version() != 0) {
    reply.mutable_error()->set_code(proto::ERROR_BAD_REQUEST);
    reply.mutable_error()->set_message(
        "a snapshot request names a version or asks for the best, not both");
    return;
  }
  const fs::path file = fs::path(run_dir) / "snapshots" / "best";
  try {
    std::error_code ec;
    if (!fs::exists(file, ec)) {
      reply.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
      reply.mutable_error()->set_message(
          "no snapshot evaluated yet: snapshots/best appears after the evaluator's first "
          "evaluation (is an evaluator running on this run?)");
      return;
    }
    const std::string bytes = common::read_file(file.string());
    const std::uint64_t version =
        policy::parse_snapshot(bytes, file.string()).metadata.policy_version;
    auto* sr = reply.mutable_snapshot();
    sr->set_snapshot_file(bytes);
    sr->set_version(version);
    sr->set_best(true);
  } catch (const std::exception& e) {
    // (error and snapshot are one oneof: setting the error drops the snapshot)
    reply.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
    reply.mutable_error()->set_message(std::string("the run's best snapshot cannot be read: ") +
                                       e.what());
  }
}

// The newest RUN_DIR/eval/policy-<N>.json with N > `after`, parsed; nullopt
// if none (or it does not parse yet: it is written atomically, so that means
// not ours).
std::optional<std::pair<std::uint64_t, nlohmann::json>> newest_evaluation(
    const std::string& run_dir, std::uint64_t after) {
  std::uint64_t best = after;
  fs::path file;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(run_dir) / "eval", ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with("policy-") || !n.ends_with(".json")) continue;
    try {
      const std::uint64_t v = std::stoull(n.substr(7, n.size() - 12));
      if (v > best) {
        best = v;
        file = e.path();
      }
    } catch (const std::exception&) {
    }
  }
  if (best == after) return std::nullopt;
  try {
    return std::make_pair(best, nlohmann::json::parse(common::read_file(file.string())));
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace

LearnerSummary run_learner(const LearnerServiceOptions& o) {
  std::ostream& log = o.log ? *o.log : std::cerr;
  const training::TrainConfig& config = o.config;
  learner::validate(config.learner);
  if (o.publish_every_updates < 1)
    throw std::invalid_argument("publish_every_updates must be >= 1, got " +
                                std::to_string(o.publish_every_updates));
  if (config.learning_starts < config.learner.batch_size) {
    throw std::invalid_argument("learning_starts (" + std::to_string(config.learning_starts) +
                                ") must be at least the batch size (" +
                                std::to_string(config.learner.batch_size) + ")");
  }
  training::prepare_run_dir(config, o.run_dir);
  const std::string run_id = training::run_id_of(o.run_dir);
  const std::uint64_t hash = wire_config_hash(config);

  // One env only for what the snapshots record (model, observation names).
  const envs::Env env(config.scenario);
  const int obs_dim = env.observation_size();
  const int act_dim = env.action_size();
  learner::Ddpg ddpg(obs_dim, act_dim, config.learner,
                     training::rate_feedback_indices(config.learner, env.observation_layout()));
  learner::ReplayBuffer replay(obs_dim, act_dim, training::replay_options(config.learner));
  const double r = config.updates_per_env_step;
  learner::RateLimiter limiter({.updates_per_insert = r,
                                .min_size_to_update = config.learning_starts,
                                .error_buffer = std::max(100.0, 2.0 * r)});
  // n-step returns are summed on the actor, which sends each transition's
  // bootstrap discount (gamma^m, m < n for the tails an episode end flushes).

  // ---- resume ---------------------------------------------------------------
  std::optional<training::LoadedCheckpoint> resumed;
  ClusterAddresses bind = o.bind;
  std::string metrics_host = o.metrics_host;
  std::uint16_t metrics_port = o.metrics_port;
  if (o.resume) {
    resumed = training::load_latest_checkpoint(o.run_dir);
    for (const auto& r : resumed->refused)
      log << "[learner] refused a checkpoint: " << r << "; using an older one\n";
    const training::LearnerCheckpoint& c = resumed->checkpoint;
    if (c.run_id != run_id || c.config_hash != training::config_hash(config) ||
        c.obs_dim != obs_dim || c.act_dim != act_dim) {
      throw std::runtime_error(resumed->path + " belongs to run '" + c.run_id + "' (config " +
                               c.config_hash + ", " + std::to_string(c.obs_dim) + " obs, " +
                               std::to_string(c.act_dim) + " actions), not to this run '" + run_id +
                               "' (config " + training::config_hash(config) + ", " +
                               std::to_string(obs_dim) + " obs, " + std::to_string(act_dim) +
                               " actions): resume with the run's own RUN_DIR/config.yaml");
    }
    ddpg.restore_state(c.learner);
    if (c.replay) {
      replay.restore_state(*c.replay);
      limiter.restore(
          {.inserts = c.counters.limiter_inserts, .updates = c.counters.limiter_updates});
    }
    // Without replay in the checkpoint the limiter starts afresh: updates wait
    // for learning_starts new transitions, then keep the ratio again.
    std::error_code ec;
    if (fs::exists(fs::path(o.run_dir) / "endpoints.json", ec)) {
      const LearnerEndpoints old = read_endpoints(o.run_dir);
      bind.ingest = reuse_port(bind.ingest, old.addresses.ingest);
      bind.broadcast = reuse_port(bind.broadcast, old.addresses.broadcast);
      bind.requests = reuse_port(bind.requests, old.addresses.requests);
      if (metrics_port == 0) {
        const auto colon = old.metrics_url.rfind(':');
        try {
          if (colon != std::string::npos)
            metrics_port =
                static_cast<std::uint16_t>(std::stoul(old.metrics_url.substr(colon + 1)));
        } catch (const std::exception&) {
        }
      }
    }
  }

  // ---- sockets and metrics --------------------------------------------------
  transport::SocketOptions sock;
  // With CURVE every peer must hold an admitted key, so remote binds are
  // allowed; without it the sockets stay on loopback unless --allow-remote.
  sock.allow_remote = o.allow_remote || o.curve.has_value();
  if (o.curve) sock.curve_server = transport::CurveServerKeys{*o.curve};
  transport::Context context;
  // Before any socket binds: libzmq consults ZAP only if a handler is there.
  std::optional<transport::ZapHandler> zap;
  if (o.curve) zap.emplace(context, o.curve_authorized);
  // Few frames queued per actor in libzmq: a rate-limited learner leaves the
  // rest in the actors' bounded rings, which then wait (actor_service.cpp),
  // instead of thousands of frames piling up here, old and unbounded in bytes.
  transport::SocketOptions ingest_sock = sock;
  ingest_sock.recv_hwm = 8;
  ingest_sock.kernel_recv_buffer = 256 * 1024;  // SO_RCVBUF, bytes: bounded in bytes too
  transport::PullReceiver ingest(context, bind.ingest, ingest_sock);
  transport::Publisher broadcast(context, bind.broadcast, sock);
  transport::ReplyServer requests(context, bind.requests, sock);

  transport::MetricsRegistry m;
  auto& m_env_steps =
      m.counter("freefloat_learner_env_steps_total", "Env steps reported by actors (whole run).");
  auto& m_received =
      m.counter("freefloat_learner_transitions_received_total", "Transitions accepted at ingest.");
  auto& m_frames = m.counter("freefloat_learner_frames_received_total", "Frames read at ingest.");
  auto& m_updates =
      m.counter("freefloat_learner_updates_total", "Learner updates applied (whole run).");
  auto& m_episodes =
      m.counter("freefloat_learner_episodes_total", "Training episodes reported by actors.");
  auto& m_diverged = m.counter("freefloat_learner_episodes_diverged_total",
                               "Training episodes the env cut short because the physics ran away "
                               "(whole run).");
  auto& m_replay = m.gauge("freefloat_learner_replay_size", "Transitions in the replay buffer.");
  auto& m_version = m.gauge("freefloat_learner_weights_version", "Newest published weights.");
  auto& m_lag = m.gauge("freefloat_learner_ingest_lag_updates",
                        "Learner updates since the weights that acted in the newest accepted batch "
                        "were published (how stale the incoming data is).");
  auto& m_critic = m.gauge("freefloat_learner_critic_loss", "Critic loss of the last update.");
  auto& m_actor_loss = m.gauge("freefloat_learner_actor_loss", "Actor loss of the last update.");
  auto& m_q = m.gauge("freefloat_learner_mean_q", "Mean Q of the last update batch.");
  auto& m_success = m.gauge("freefloat_learner_train_success_ratio",
                            "Success rate of the last 100 training episodes (with noise).");
  auto& m_actors = m.gauge("freefloat_learner_actors", "Actors seen in the last 10 s.");
  auto& m_joins = m.counter("freefloat_learner_joins_total",
                            "Join requests answered (the log shows at most 10 per 10 s).");
  auto& m_busy = m.gauge("freefloat_learner_update_busy_ratio",
                         "Share of wall time spent in updates over the last ~2 s (near 1: the "
                         "learner is the bottleneck; lower: it waits for the actors' data).");
  auto& m_lost = m.counter("freefloat_learner_batches_lost_total",
                           "Gaps in actors' batch sequence numbers (dropped on the way).");
  auto& m_checkpoints =
      m.counter("freefloat_learner_checkpoints_total", "Checkpoints written by this process.");
  auto& m_zap_denied = m.counter("freefloat_learner_curve_denied_total",
                                 "CURVE handshakes refused by the ZAP allow-list.");
  auto& m_eval_version =
      m.gauge("freefloat_eval_policy_version", "Weights version of the newest evaluated snapshot.");
  auto& m_eval_success = m.gauge("freefloat_eval_success_ratio",
                                 "Success rate of the newest evaluated snapshot (spec §6).");
  auto& m_eval_capture_avoid = m.gauge("freefloat_eval_capture_avoid_ratio",
                                       "Capture + avoid rate of the newest evaluation.");
  auto& m_eval_min_d = m.gauge("freefloat_eval_min_distance_meters",
                               "Mean over episodes of min d, newest evaluation.");
  auto& m_eval_min_theta = m.gauge("freefloat_eval_min_orientation_degrees",
                                   "Mean over episodes of min theta, newest evaluation.");
  auto& m_eval_episodes =
      m.gauge("freefloat_eval_episodes", "Episodes in the newest evaluation suite.");
  auto& m_eval_diverged =
      m.gauge("freefloat_eval_diverged_episodes",
              "Episodes of the newest evaluation cut short by a physics divergence.");
  std::array<transport::Counter*, transport::kRejectReasonCount> m_rejected{};
  for (std::size_t i = 0; i < transport::kRejectReasonCount; ++i) {
    m_rejected[i] = &m.counter(
        "freefloat_learner_frames_rejected_total", "Ingest frames refused, by reason.",
        {{"reason", std::string(transport::reason_label(static_cast<RejectReason>(i)))}});
  }
  transport::MetricsServerOptions http_opts;
  http_opts.host = metrics_host;
  http_opts.port = metrics_port;
  http_opts.allow_remote = o.allow_remote;
  transport::MetricsHttpServer http(m, http_opts);
  transport::MetricsJsonlWriter jsonl(
      (fs::path(o.run_dir) / "metrics.jsonl").string(), m,
      std::chrono::milliseconds(static_cast<std::int64_t>(1000.0 * config.report_seconds)));

  write_endpoints(o.run_dir,
                  {.addresses = {ingest.endpoint(), broadcast.endpoint(), requests.endpoint()},
                   .metrics_url = http.url(),
                   .pid = static_cast<int>(::getpid())});
  log << "[learner] run " << run_id << " (" << config.scenario.name << ", " << obs_dim << " obs, "
      << act_dim << " actions): ingest " << ingest.endpoint() << ", broadcast "
      << broadcast.endpoint() << ", requests " << requests.endpoint() << ", metrics " << http.url()
      << (o.curve ? ", CURVE on (" + std::to_string(o.curve_authorized.size()) + " keys admitted)"
                  : std::string(", no CURVE"))
      << "\n"
      << std::flush;

  // ---- state ----------------------------------------------------------------
  transport::Expectations want{.run_id = run_id,
                               .config_hash = hash,
                               .obs_dim = static_cast<std::uint32_t>(obs_dim),
                               .act_dim = static_cast<std::uint32_t>(act_dim)};
  transport::TransitionDecoder decoder(want);
  transport::RejectCounter rejects;
  std::map<std::uint32_t, ActorState> actors;
  std::deque<bool> recent_success;
  std::int64_t env_steps = 0, transitions = 0, episodes = 0, episodes_diverged = 0;
  std::uint64_t version = 0, latest_snapshot = 0;
  std::string weights_frame;  // the newest PolicyWeights frame (also for joins)
  proto::PolicyWeights weights_msg;
  learner::UpdateStats stats;
  std::string last_snapshot_path;
  const auto start = Clock::now();
  const std::string config_yaml = training::to_yaml(config);
  std::int64_t next_snapshot =
      config.evaluation.every_env_steps > 0 ? config.evaluation.every_env_steps : -1;
  std::int64_t last_publish_updates = 0;
  double wall_offset = 0.0;  // wall time of earlier runs of this run (resumes)
  std::uint32_t resumes = 0;
  // Random per process (docs/protocol.md, PolicyWeights.learner_instance).
  const std::uint64_t instance = common::derive_seed(
      static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()),
      static_cast<std::uint64_t>(::getpid()));
  if (resumed) {
    const training::CheckpointCounters& k = resumed->checkpoint.counters;
    env_steps = k.env_steps;
    transitions = k.transitions;
    episodes = k.episodes;
    episodes_diverged = k.episodes_diverged;
    // Versions only grow: above the checkpoint's and every snapshot on disk
    // (the killed learner may have written some after its last checkpoint).
    version = std::max(k.weights_version,
                       detail::highest_policy_version(fs::path(o.run_dir) / "snapshots", ".pb"));
    latest_snapshot = k.latest_snapshot_version;
    if (k.next_snapshot_env_steps > 0) next_snapshot = k.next_snapshot_env_steps;
    wall_offset = k.wall_seconds;
    resumes = k.resumes + 1;
    for (bool b : k.recent_success) recent_success.push_back(b);
    last_publish_updates = ddpg.updates();
    m_env_steps.inc(static_cast<double>(env_steps));
    m_received.inc(static_cast<double>(transitions));
    m_episodes.inc(static_cast<double>(episodes));
    m_diverged.inc(static_cast<double>(episodes_diverged));
    m_updates.inc(static_cast<double>(ddpg.updates()));
    log << "[learner] resumed from " << resumed->path << " (resume " << resumes
        << "): " << env_steps << " env steps, " << ddpg.updates() << " updates, weights version "
        << version << ", replay "
        << (resumed->checkpoint.replay ? "restored" : "empty (not in the checkpoint)") << "\n"
        << std::flush;
  }
  training::EpisodeLog episode_log(o.run_dir);
  const auto wall_now = [&] { return wall_offset + seconds_since(start); };
  std::string last_checkpoint_path;
  auto last_checkpoint = Clock::now();
  const auto checkpoint = [&] {
    training::LearnerCheckpoint c;
    c.run_id = run_id;
    c.config_hash = training::config_hash(config);
    c.obs_dim = obs_dim;
    c.act_dim = act_dim;
    training::CheckpointCounters& k = c.counters;
    k.env_steps = env_steps;
    k.transitions = transitions;
    k.episodes = episodes;
    k.episodes_diverged = episodes_diverged;
    k.weights_version = version;
    k.latest_snapshot_version = latest_snapshot;
    k.next_snapshot_env_steps = next_snapshot;
    k.wall_seconds = wall_now();
    const auto counts = limiter.counts();
    k.limiter_inserts = counts.inserts;
    k.limiter_updates = counts.updates;
    k.recent_success.assign(recent_success.begin(), recent_success.end());
    k.resumes = resumes;
    c.learner = ddpg.save_state();
    if (config.checkpoint.replay) c.replay = replay.save_state();
    last_checkpoint_path = training::write_checkpoint(o.run_dir, c, config.checkpoint.keep);
    last_checkpoint = Clock::now();
    m_checkpoints.inc();
  };
  std::uint64_t last_eval_seen = 0;
  auto last_eval_poll = Clock::now() - std::chrono::hours(1);
  std::uint64_t zap_denied_seen = 0;
  std::int64_t env_steps_reported = env_steps, updates_reported = ddpg.updates();

  const auto current_snapshot = [&] {
    return training::build_snapshot(
        ddpg, env.model(), env.observation_layout(), config,
        {.version = version, .env_steps = static_cast<std::uint64_t>(env_steps), .run_id = run_id});
  };
  // Ingest window (proto PolicyWeights.ingested): every broadcast carries,
  // per actor, the sequence after the newest frame ingested; when those acks
  // change the current weights go out again (at most every kAckInterval), so
  // an actor waiting on its window hears within milliseconds.
  constexpr double kAckInterval = 0.005;  // s
  bool acks_changed = false;
  auto last_broadcast = Clock::now();
  const auto broadcast_weights = [&] {
    weights_msg.clear_ingested();
    for (const auto& [id, a] : actors) {
      proto::IngestAck* ack = weights_msg.add_ingested();
      ack->set_actor_id(id);
      ack->set_next_sequence(a.next_sequence);
    }
    transport::encode(weights_msg, weights_frame);
    broadcast.publish(weights_frame);
    acks_changed = false;
    last_broadcast = Clock::now();
  };
  // Updates at which each recent version was published: the ingest lag metric.
  // A fixed ring indexed by version (no allocation per publish); a slot
  // holds the version it was written for, so an overwritten one is not read.
  constexpr std::size_t kPublishedKept = 4096;
  struct Published {
    std::uint64_t version = 0;
    std::int64_t updates = 0;
  };
  std::vector<Published> published_at(kPublishedKept);
  const auto publish = [&] {
    ++version;
    *weights_msg.mutable_header() = transport::make_header(run_id, hash);
    weights_msg.set_version(version);
    weights_msg.set_learner_instance(instance);
    *weights_msg.mutable_policy() = to_wire(current_snapshot());
    broadcast_weights();
    published_at[version % kPublishedKept] = {version, ddpg.updates()};
    m_version.set(static_cast<double>(version));
    last_publish_updates = ddpg.updates();
  };
  const auto snapshot = [&] {
    if (ddpg.updates() != last_publish_updates || version == 0) publish();
    last_snapshot_path = training::write_snapshot(o.run_dir, current_snapshot());
    latest_snapshot = version;
    log << "[learner] snapshot " << last_snapshot_path << " at " << env_steps << " env steps, "
        << ddpg.updates() << " updates, ingest lag " << m_lag.value() << " updates\n"
        << std::flush;
  };
  const auto success_rate = [&] {
    if (recent_success.empty()) return 0.0;
    double s = 0;
    for (bool b : recent_success) s += b ? 1.0 : 0.0;
    return s / static_cast<double>(recent_success.size());
  };

  // episodes.jsonl write errors, likewise.
  bool episodes_failing = false;
  const auto accept_batch = [&] {
    const auto& b = decoder.batch();
    if (const Published& p = published_at[b.policy_version() % kPublishedKept];
        p.version == b.policy_version() && p.version != 0) {
      m_lag.set(static_cast<double>(ddpg.updates() - p.updates));
    }
    const auto n = static_cast<std::int64_t>(decoder.size());
    if (config.learner.normalize_observations && n > 0) {
      ddpg.observe(Eigen::Map<const Eigen::MatrixXf>(b.obs().data(), obs_dim, n));
    }
    for (std::int64_t i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      replay.add(decoder.obs(k).data(), decoder.action(k).data(), decoder.reward(k),
                 decoder.next_obs(k).data(), decoder.discount(k));
    }
    // The limiter ties updates to env steps (updates_per_env_step), not to
    // transitions: hindsight copies (actors/collector.hpp) ride along free.
    if (b.env_steps() > 0) limiter.try_insert(static_cast<std::int64_t>(b.env_steps()));
    transitions += n;
    env_steps += static_cast<std::int64_t>(b.env_steps());
    m_received.inc(static_cast<double>(n));
    std::int64_t diverged_in_batch = 0;
    for (const auto& e : b.episodes()) {
      ++episodes;
      diverged_in_batch += e.diverged() ? 1 : 0;
      recent_success.push_back(e.success());
      if (recent_success.size() > 100) recent_success.pop_front();
      episode_log.append({.env_steps = env_steps,
                          .actor = b.actor_id(),
                          .episode_return = e.episode_return(),
                          .length = static_cast<int>(e.length()),
                          .success = e.success(),
                          .capture_avoid = e.capture_avoid(),
                          .wall_seconds = wall_now(),
                          .min_d = e.min_distance_m(),
                          .min_theta_deg = e.min_orientation_deg(),
                          .diverged = e.diverged()});
    }
    episodes_diverged += diverged_in_batch;
    m_diverged.inc(static_cast<double>(diverged_in_batch));
    if (b.episodes_size() > 0) {
      const bool written = episode_log.flush();
      if (written == episodes_failing) {  // the state changed: say so once
        episodes_failing = !written;
        log << "[learner] " << episode_log.path()
            << (written ? " is written again (" + std::to_string(episode_log.records_lost()) +
                              " episode records lost in all)"
                        : ": cannot write (disk full?); training goes on, episode records are "
                          "lost (counted) until it can write again")
            << "\n"
            << std::flush;
      }
    }
    m_episodes.inc(b.episodes_size());
    auto [it, fresh] = actors.try_emplace(b.actor_id());
    ActorState& a = it->second;
    if (fresh) {
      const transport::Labels labels{{"actor", std::to_string(b.actor_id())}};
      a.last_seen_gauge = &m.gauge("freefloat_learner_actor_last_seen_timestamp_seconds",
                                   "Unix time of the last accepted batch from each actor.", labels);
      a.transitions_counter = &m.counter("freefloat_learner_actor_transitions_total",
                                         "Transitions accepted from each actor.", labels);
      a.diverged_counter =
          &m.counter("freefloat_learner_actor_episodes_diverged_total",
                     "Episodes each actor's envs cut short because the physics ran away.", labels);
      log << "[learner] actor " << b.actor_id() << " is sending (sequence " << b.sequence() << ")\n"
          << std::flush;
    } else if (b.sequence() > a.next_sequence) {
      a.batches_lost += b.sequence() - a.next_sequence;
      m_lost.inc(static_cast<double>(b.sequence() - a.next_sequence));
    }
    // A restarted actor starts again at 0: not a gap.
    a.next_sequence = b.sequence() + 1;
    acks_changed = true;
    a.last_seen = Clock::now();
    a.transitions += static_cast<std::uint64_t>(n);
    a.last_seen_gauge->set(
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
    a.transitions_counter->inc(static_cast<double>(n));
    a.diverged_counter->inc(static_cast<double>(diverged_in_batch));
  };

  proto::Request request;
  proto::Reply reply;
  constexpr int kJoinLinesPerWindow = 10;
  auto join_window_start = Clock::now();
  int join_lines = 0;
  std::int64_t joins_not_logged = 0;
  const auto handle = [&](std::string_view frame, std::string& out) {
    reply.Clear();
    *reply.mutable_header() = transport::make_header(run_id, hash);
    const transport::Status s = transport::decode_request(frame, want, request);
    // A discovery join (dims and hash 0) asks for the run's config; it has
    // passed checksum, parsing and header checks. The actor then joins again
    // with its dims and hash, checked strictly.
    const bool discovery = !s && s.reason() == RejectReason::kShape && request.has_join() &&
                           request.join().obs_dim() == 0 && request.join().act_dim() == 0 &&
                           request.join().config_hash() == 0;
    if (!s && !discovery) {
      auto* e = reply.mutable_error();
      e->set_code(s.reason() == RejectReason::kConfigHash || s.reason() == RejectReason::kShape
                      ? proto::ERROR_CONFIG_MISMATCH
                  : s.reason() == RejectReason::kRunId ? proto::ERROR_WRONG_RUN
                                                       : proto::ERROR_BAD_REQUEST);
      e->set_message("learner refused the request (" +
                     std::string(transport::reason_label(s.reason())) + "): " + s.detail());
    } else if (request.has_join()) {
      auto* j = reply.mutable_join();
      *j->mutable_weights() = weights_msg;
      j->set_run_id(run_id);
      j->set_config_yaml(config_yaml);
      j->set_config_hash(hash);
      j->set_run_seed(config.seed);
      j->set_env_steps(static_cast<std::uint64_t>(env_steps));
      if (!discovery) {
        m_joins.inc();
        // A peer re-joining in a loop must not flood the log: at most
        // kJoinLinesPerWindow lines per 10 s, the rest counted.
        if (seconds_since(join_window_start) >= 10.0) {
          join_window_start = Clock::now();
          join_lines = 0;
        }
        if (join_lines < kJoinLinesPerWindow) {
          ++join_lines;
          log << "[learner] actor " << request.join().actor_id() << " joined (pid "
              << request.join().pid() << "), weights version " << version;
          if (joins_not_logged > 0) {
            log << " (" << joins_not_logged << " earlier joins not logged, "
                << "freefloat_learner_joins_total counts them all)";
            joins_not_logged = 0;
          }
          log << "\n" << std::flush;
        } else {
          ++joins_not_logged;
        }
      }
    } else if (request.has_status()) {
      auto* st = reply.mutable_status();
      st->set_env_steps(static_cast<std::uint64_t>(env_steps));
      st->set_transitions_received(static_cast<std::uint64_t>(transitions));
      st->set_transitions_rejected(rejects.total());
      st->set_updates(static_cast<std::uint64_t>(ddpg.updates()));
      st->set_episodes(static_cast<std::uint64_t>(episodes));
      st->set_episodes_diverged(static_cast<std::uint64_t>(episodes_diverged));
      st->set_replay_size(static_cast<std::uint64_t>(replay.size()));
      st->set_replay_capacity(static_cast<std::uint64_t>(replay.capacity()));
      st->set_weights_version(version);
      st->set_latest_snapshot_version(latest_snapshot);
      st->set_uptime_seconds(seconds_since(start));
      st->set_resumes(resumes);
      st->set_eval_policy_version(last_eval_seen);
      st->set_eval_success_rate(m_eval_success.value());
      st->set_recent_success_rate(success_rate());
      st->set_update_busy_ratio(m_busy.value());
      for (const auto& [id, a] : actors) {
        auto* as = st->add_actors();
        as->set_actor_id(id);
        as->set_last_seen_seconds_ago(seconds_since(a.last_seen));
        as->set_transitions(a.transitions);
        as->set_batches_lost(a.batches_lost);
      }
    } else if (request.has_snapshot() && request.snapshot().best()) {
      answer_best_snapshot(request.snapshot(), o.run_dir, reply);
    } else if (request.has_snapshot()) {
      const std::uint64_t v = request.snapshot().version();
      const fs::path dir = fs::path(o.run_dir) / "snapshots";
      const fs::path file = v == 0 ? dir / "latest" : dir / ("policy-" + std::to_string(v) + ".pb");
      std::error_code ec;
      if (latest_snapshot == 0 || !fs::exists(file, ec)) {
        auto* e = reply.mutable_error();
        e->set_code(proto::ERROR_NOT_FOUND);
        e->set_message(v == 0 ? "no snapshot written yet"
                              : "snapshot version " + std::to_string(v) + " not found (latest is " +
                                    std::to_string(latest_snapshot) + ")");
      } else {
        auto* sr = reply.mutable_snapshot();
        sr->set_snapshot_file(common::read_file(file.string()));
        sr->set_version(v == 0 ? latest_snapshot : v);
      }
    }
    transport::encode(reply, out);
  };

  // ---- loop -----------------------------------------------------------------
  publish();  // version 1: the initial actor, so joins never wait
  LearnerSummary summary;
  // Whole-run budgets: a resumed run counts from its checkpoint's totals.
  const std::int64_t max_env_steps = o.max_env_steps.value_or(config.max_env_steps);
  const double max_minutes = o.max_minutes.value_or(config.max_minutes);
  if (resumed) {
    log << "[learner] budget over the whole run: "
        << (max_env_steps > 0 ? std::to_string(max_env_steps) + " env steps"
                              : std::string("no env-step limit"))
        << ", "
        << (max_minutes > 0 ? std::to_string(max_minutes) + " learner minutes"
                            : std::string("no time limit"))
        << " (so far " << env_steps << " env steps, " << wall_now() / 60.0 << " minutes)\n"
        << std::flush;
  }
  const auto budget_reached = [&] {
    if (max_env_steps > 0 && env_steps >= max_env_steps) return true;
    return max_minutes > 0 && wall_now() >= 60.0 * max_minutes;
  };
  // metrics.jsonl write errors (a full disk) are logged once per outage.
  bool metrics_failing = false;
  // Time in updates per window, for freefloat_learner_update_busy_ratio.
  double update_seconds = 0.0;
  auto busy_window_start = Clock::now();
  while (true) {
    if (o.stop && o.stop->load()) {
      summary.stopped_early = true;
      break;
    }
    if (budget_reached()) break;
    if (const double window = seconds_since(busy_window_start); window >= 2.0) {
      m_busy.set(std::min(1.0, update_seconds / window));
      update_seconds = 0.0;
      busy_window_start = Clock::now();
    }
    bool busy = false;
    // Ingest: only while the rate limiter lets inserts through, so a learner
    // that is behind leaves frames in the (bounded) socket queues and the
    // actors' own queues absorb (and count) the excess.
    for (int i = 0; i < 64 && limiter.can_insert(); ++i) {
      const auto frame = ingest.receive(std::chrono::milliseconds(0));
      if (!frame) break;
      busy = true;
      m_frames.inc();
      const transport::Status s = decoder.decode(*frame);
      if (!s) {
        m_rejected[static_cast<std::size_t>(s.reason())]->inc();
        if (rejects.record(s.reason())) {
          log << "[learner] refused an ingest frame (" << transport::reason_label(s.reason())
              << "): " << s.detail() << " (further ones of this kind are only counted)\n"
              << std::flush;
        }
        continue;
      }
      accept_batch();
    }
    if (acks_changed && seconds_since(last_broadcast) >= kAckInterval) broadcast_weights();
    // Updates, bounded per round so requests and ingest stay responsive.
    const auto round_start = Clock::now();
    while (seconds_since(round_start) < 0.02 && limiter.try_update()) {
      const auto update_start = Clock::now();
      stats = ddpg.update_from(replay);
      update_seconds += seconds_since(update_start);
      busy = true;
      if (ddpg.updates() - last_publish_updates >= o.publish_every_updates) publish();
    }
    if (next_snapshot > 0 && env_steps >= next_snapshot) {
      snapshot();
      while (next_snapshot <= env_steps) next_snapshot += config.evaluation.every_env_steps;
    }
    requests.serve_once(handle, std::chrono::milliseconds(busy ? 0 : 2));
    if (config.checkpoint.every_seconds > 0 &&
        seconds_since(last_checkpoint) >= config.checkpoint.every_seconds) {
      checkpoint();
    }
    if (seconds_since(last_eval_poll) >= 1.0) {
      last_eval_poll = Clock::now();
      if (auto e = newest_evaluation(o.run_dir, last_eval_seen)) {
        last_eval_seen = e->first;
        const nlohmann::json& j = e->second;
        m_eval_version.set(static_cast<double>(e->first));
        m_eval_success.set(j.value("success_rate", 0.0));
        m_eval_capture_avoid.set(j.value("capture_avoid_rate", 0.0));
        m_eval_min_d.set(j.value("min_d_mean", 0.0));
        m_eval_min_theta.set(j.value("min_theta_deg_mean", 0.0));
        m_eval_episodes.set(j.value("episodes", 0.0));
        m_eval_diverged.set(j.value("diverged_episodes", 0.0));
      }
    }
    if (zap && zap->denied() > zap_denied_seen) {
      m_zap_denied.inc(static_cast<double>(zap->denied() - zap_denied_seen));
      zap_denied_seen = zap->denied();
    }
    m_env_steps.inc(static_cast<double>(env_steps - env_steps_reported));
    env_steps_reported = env_steps;
    m_updates.inc(static_cast<double>(ddpg.updates() - updates_reported));
    updates_reported = ddpg.updates();
    m_replay.set(static_cast<double>(replay.size()));
    m_critic.set(stats.critic_loss);
    m_actor_loss.set(stats.actor_loss);
    m_q.set(stats.mean_q);
    m_success.set(success_rate());
    int live = 0;
    for (const auto& [id, a] : actors) live += seconds_since(a.last_seen) < 10.0 ? 1 : 0;
    m_actors.set(live);
    const std::uint64_t lost_before = jsonl.lines_lost();
    const bool wrote = jsonl.maybe_write();
    if (jsonl.lines_lost() > lost_before && !metrics_failing) {
      log << "[learner] " << jsonl.last_error()
          << "; training goes on, metrics lines are lost (counted) until it can write again\n"
          << std::flush;
      metrics_failing = true;
    } else if (wrote && metrics_failing) {
      log << "[learner] metrics.jsonl is written again (" << jsonl.lines_lost()
          << " lines lost in all)\n"
          << std::flush;
      metrics_failing = false;
    }
  }
  limiter.close();
  snapshot();
  checkpoint();
  episode_log.flush();
  m_env_steps.inc(static_cast<double>(env_steps - env_steps_reported));
  m_updates.inc(static_cast<double>(ddpg.updates() - updates_reported));
  jsonl.write();
  summary.env_steps = env_steps;
  summary.transitions = transitions;
  summary.frames_rejected = static_cast<std::int64_t>(rejects.total());
  summary.updates = ddpg.updates();
  summary.weights_version = version;
  summary.final_snapshot = last_snapshot_path;
  summary.final_checkpoint = last_checkpoint_path;
  summary.resumes = resumes;
  const nlohmann::json final_json = {{"run_dir", o.run_dir},
                                     {"env_steps", env_steps},
                                     {"transitions", transitions},
                                     {"frames_rejected", summary.frames_rejected},
                                     {"rejected_by_reason", rejects.summary()},
                                     {"updates", ddpg.updates()},
                                     {"episodes", episodes},
                                     {"episodes_diverged", episodes_diverged},
                                     {"wall_s", seconds_since(start)},
                                     {"wall_s_total", wall_now()},
                                     {"resumes", resumes},
                                     {"final_checkpoint", last_checkpoint_path},
                                     {"eval_policy_version", last_eval_seen},
                                     {"stopped_early", summary.stopped_early},
                                     {"final_policy_version", version},
                                     {"final_snapshot", last_snapshot_path}};
  common::write_file_atomically((fs::path(o.run_dir) / "summary.json").string(),
                                final_json.dump(2) + "\n");
  log << "[learner] stopped: " << env_steps << " env steps, " << transitions
      << " transitions, rejected " << rejects.summary() << ", " << ddpg.updates()
      << " updates, weights version " << version << "\n"
      << std::flush;
  return summary;
}

}  // namespace freefloat::services
