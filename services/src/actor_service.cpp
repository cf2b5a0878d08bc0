#include "freefloat/services/actor_service.hpp"

#include "actor_join.hpp"

#include "freefloat/actors/collector.hpp"
#include "freefloat/metrics/heartbeat.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

namespace freefloat::services {

namespace {

using Clock = std::chrono::steady_clock;

bool stopping(const StopFlag* stop) { return stop && stop->load(); }

// Bounded ring of encoded frames whose strings keep their capacity, so the
// steady state does not allocate per batch.
constexpr int kIngestHighWaterMark = 4;  // frames libzmq queues per peer on the ingest stream
constexpr int kIngestKernelBuffer = 256 * 1024;  // bytes the kernel holds for it (SO_SNDBUF)

class FrameRing {
 public:
  explicit FrameRing(std::size_t capacity) : frames_(capacity) {}
  bool full() const { return size_ == frames_.size(); }
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return frames_.size(); }
  // The slot to encode the next frame into; the caller must ensure !full().
  std::string& back_slot() { return frames_[(head_ + size_) % frames_.size()]; }
  void push() { ++size_; }
  std::string& front() { return frames_[head_]; }
  void pop() {
    head_ = (head_ + 1) % frames_.size();
    --size_;
  }

 private:
  std::vector<std::string> frames_;
  std::size_t head_ = 0, size_ = 0;
};

// The actor's side of the ingest window (proto PolicyWeights.ingested).
// Without it frames queue in this actor's ring, both libzmq pipes and both
// kernel buffers (measured: 22 000-43 000 learner updates between the
// weights that acted and the update that took the data, with a 50 000
// replay), and the learner trains on data of a policy long gone. The window
// holds stepping while `frames` sealed frames are not acknowledged; it is off
// until this learner instance has acknowledged anything (an older learner
// never does), and it lets go while acks stop for kAckSilence (a learner that
// is away: then the ring and its drop count take over, as before).
class IngestWindow {
 public:
  explicit IngestWindow(std::uint64_t frames) : frames_(frames) {}
  void new_learner() {
    seen_ = false;
    acked_ = 0;
  }
  void read_acks(const proto::PolicyWeights& w, std::uint32_t actor_id) {
    for (const proto::IngestAck& a : w.ingested()) {
      if (a.actor_id() != actor_id) continue;
      if (!seen_ || a.next_sequence() > acked_) {
        acked_ = a.next_sequence();
        last_progress_ = Clock::now();
      }
      seen_ = true;
    }
  }
  bool must_wait(std::uint64_t sealed) const {
    if (frames_ == 0 || !seen_) return false;
    const std::uint64_t in_flight = sealed > acked_ ? sealed - acked_ : 0;
    return in_flight >= frames_ && Clock::now() - last_progress_ < kAckSilence;
  }

 private:
  static constexpr std::chrono::seconds kAckSilence{2};
  std::uint64_t frames_;
  bool seen_ = false;
  std::uint64_t acked_ = 0;
  Clock::time_point last_progress_{};
};

// One control step can emit more transitions than a batch has room for (E
// envs, and up to n each when n-step episodes end), so a full batch is
// handed to `seal` before the next transition goes in.
class BatchSink final : public actors::TransitionSink {
 public:
  BatchSink(transport::TransitionBatchBuilder& builder, int obs_dim, int act_dim,
            std::function<void()> seal)
      : builder_(builder), obs_dim_(obs_dim), act_dim_(act_dim), seal_(std::move(seal)) {}
  void add(const actors::NStepTransition& t) override {
    if (builder_.full()) seal_();
    builder_.add({t.obs, static_cast<std::size_t>(obs_dim_)},
                 {t.action, static_cast<std::size_t>(act_dim_)}, t.reward,
                 {t.next_obs, static_cast<std::size_t>(obs_dim_)}, t.discount == 0.0f, false,
                 t.discount, t.relabelled ? 0U : static_cast<std::uint32_t>(t.env_steps));
  }
  void episode_end(const actors::EpisodeSummary& s) override {
    summary_.Clear();
    summary_.set_episode_return(s.episode_return);
    summary_.set_length(static_cast<std::uint32_t>(s.length));
    summary_.set_success(s.success);
    // The collector reports capture_avoid = success and no contact; contact
    // alone is not kept, so it is known only for successful episodes.
    summary_.set_obstacle_contact(s.success && !s.capture_avoid);
    summary_.set_capture_avoid(s.capture_avoid);
    summary_.set_min_distance_m(static_cast<float>(s.min_d));
    summary_.set_min_orientation_deg(static_cast<float>(s.min_theta * 180.0 / M_PI));
    summary_.set_env_index(static_cast<std::uint32_t>(s.env));
    summary_.set_diverged(s.diverged);
    builder_.add_episode(summary_);
  }

 private:
  transport::TransitionBatchBuilder& builder_;
  proto::EpisodeSummary summary_;
  int obs_dim_, act_dim_;
  std::function<void()> seal_;
};

// The actor's Prometheus series and what /healthz and /readyz read (from
// the server's thread: atomics only).
struct ActorMetrics {
  explicit ActorMetrics(metrics::MetricsRegistry& m)
      : env_steps(m.counter("freefloat_actor_env_steps_total", "Env steps stepped.")),
        episodes(m.counter("freefloat_actor_episodes_total", "Episodes finished.")),
        diverged(m.counter("freefloat_actor_episodes_diverged_total",
                           "Episodes cut short by a physics divergence.")),
        sent(m.counter("freefloat_actor_batches_sent_total", "Transition batches sent.")),
        dropped(m.counter("freefloat_actor_batches_dropped_total",
                          "Batches dropped from a full ring (the learner away).")),
        backpressure(m.counter("freefloat_actor_backpressure_waits_total",
                               "Loop turns waiting for the learner to take frames (~2 ms).")),
        window(m.counter("freefloat_actor_window_waits_total",
                         "Loop turns waiting for the learner's acks (~1 ms).")),
        weights_version(m.gauge("freefloat_actor_weights_version", "Weights version acted on.")),
        weight_updates(
            m.counter("freefloat_actor_weight_updates_total", "Policy rebuilds after the join.")),
        curriculum_level(m.gauge("freefloat_actor_curriculum_level",
                                 "Training curriculum level of the next resets (1 = the whole "
                                 "scenario).")) {}
  // Counters follow the summary's totals (each publish adds the difference).
  void publish(const ActorSummary& s) {
    const auto add = [](metrics::Counter& c, double total) {
      if (total > c.value()) c.inc(total - c.value());
    };
    add(env_steps, static_cast<double>(s.env_steps));
    add(episodes, static_cast<double>(s.episodes));
    add(diverged, static_cast<double>(s.episodes_diverged));
    add(sent, static_cast<double>(s.batches_sent));
    add(dropped, static_cast<double>(s.batches_dropped));
    add(backpressure, static_cast<double>(s.backpressure_waits));
    add(window, static_cast<double>(s.window_waits));
    add(weight_updates, static_cast<double>(s.weight_updates));
    weights_version.set(static_cast<double>(s.weights_version));
    curriculum_level.set(s.curriculum_level);
  }
  metrics::Counter &env_steps, &episodes, &diverged, &sent, &dropped, &backpressure, &window;
  metrics::Gauge& weights_version;
  metrics::Counter& weight_updates;
  metrics::Gauge& curriculum_level;
  std::atomic<bool> joined{false};
  metrics::Heartbeat heartbeat;
};

// The actor's steady state once joined: step the environments with the
// newest weights, seal transitions into frames, send them within the ingest
// window and the ring's backpressure, and report.
class ActorLoop {
 public:
  ActorLoop(const ActorServiceOptions& o, transport::Context& context,
            transport::Subscriber& weights_sub, const training::TrainConfig& config,
            actors::Collector& collector, const transport::Expectations& want,
            const proto::JoinReply& joined, ActorMetrics& metrics, std::ostream& log)
      : o_(o),
        metrics_(metrics),
        log_(log),
        weights_sub_(weights_sub),
        collector_(collector),
        want_(want),
        obs_dim_(collector.observation_size()),
        act_dim_(collector.action_size()),
        policy_(
            std::make_unique<policy::Policy>(from_wire(joined.weights().policy(), "join weights"))),
        ws_(policy_->make_workspace(collector.envs())),
        instance_(joined.weights().learner_instance()),
        builder_(transport::make_header(joined.run_id(), joined.config_hash()), o.actor_id,
                 static_cast<std::uint32_t>(obs_dim_), static_cast<std::uint32_t>(act_dim_),
                 o.batch_transitions),
        push_(context, o.learner.ingest, ingest_socket(o.socket)),
        frames_per_step_(frames_per_step(config, collector, o.batch_transitions)),
        ring_(std::max(o.queue_frames, 2 * frames_per_step_)),
        window_(o.window_frames),
        sink_(builder_, obs_dim_, act_dim_, [this] { seal(); }),
        held_(config.collector.decision_interval > 1) {
    summary_.weights_version = joined.weights().version();
    summary_.curriculum_level = collector.curriculum_level();
    builder_.set_policy_version(summary_.weights_version);
    // Held decisions (decision interval > 1): the collector asks for the
    // network's decision and applies the rate feedback itself on every step.
    if (policy_->decision_interval() != config.collector.decision_interval) {
      throw std::runtime_error("the learner's weights decide every " +
                               std::to_string(policy_->decision_interval()) +
                               " control steps but the run's config says " +
                               std::to_string(config.collector.decision_interval) +
                               " (learner.decision_interval); a learner of another build?");
    }
  }

  ActorSummary run() {
    const auto act = [this](const envs::RowMatrixXf& obs, envs::RowMatrixXf& actions) {
      // Row-major (envs x obs) has the layout of column-major (obs x envs).
      const Eigen::Map<const Eigen::MatrixXf> in(obs.data(), obs_dim_, obs.rows());
      Eigen::Map<Eigen::MatrixXf> out(actions.data(), act_dim_, actions.rows());
      if (held_) {
        policy_->decide_batch(in, out, ws_);
      } else {
        policy_->act_batch(in, out, ws_);
      }
    };
    while (!stopping(o_.stop) &&
           (o_.max_env_steps <= 0 || collector_.env_steps() < o_.max_env_steps)) {
      metrics_.heartbeat.beat();
      follow_weights();
      if (wait_for_learner()) continue;
      collector_.step(act, sink_);
      if (builder_.full()) seal();
      flush();
      report();
    }
    summary_.env_steps = collector_.env_steps();
    summary_.episodes = collector_.episodes();
    summary_.episodes_diverged = collector_.diverged_episodes();
    drain();
    metrics_.publish(summary_);
    log_ << "[actor " << o_.actor_id << "] stopped: " << summary_.env_steps << " env steps, "
         << summary_.batches_sent << " batches sent, " << summary_.batches_dropped << " dropped, "
         << summary_.backpressure_waits << " backpressure waits, " << summary_.window_waits
         << " window waits, " << summary_.episodes_diverged << " of " << summary_.episodes
         << " episodes diverged\n"
         << std::flush;
    return summary_;
  }

 private:
  // A short libzmq queue on the ingest stream: frames wait in this actor's
  // bounded ring (and the actor waits, below) rather than by the thousand in
  // socket buffers, which are unbounded in bytes and minutes out of date by
  // the time a rate-limited learner reads them.
  static transport::SocketOptions ingest_socket(transport::SocketOptions s) {
    s.send_hwm = std::min(s.send_hwm, kIngestHighWaterMark);
    s.kernel_send_buffer = kIngestKernelBuffer;
    return s;
  }
  // The most frames one control step can seal: every env ending an episode
  // at once, with its n-step tail and its hindsight copies.
  static std::size_t frames_per_step(const training::TrainConfig& config,
                                     const actors::Collector& collector, std::size_t batch) {
    const std::size_t per_step =
        static_cast<std::size_t>(collector.envs()) *
        static_cast<std::size_t>(config.collector.n_step +
                                 config.collector.hindsight_goals * config.scenario.episode_steps);
    return per_step / batch + 2;
  }

  void seal() {
    if (ring_.full()) {
      // Learner away for long: drop the oldest (its sequence number is
      // already spent, so the learner sees the gap).
      ring_.pop();
      ++summary_.batches_dropped;
    }
    builder_.finish(ring_.back_slot());
    ring_.push();
  }

  void flush() {
    while (!ring_.empty() && Clock::now() >= next_send_try_) {
      if (push_.try_send(ring_.front()) == transport::SendResult::kSent) {
        ring_.pop();
        ++summary_.batches_sent;
        send_backoff_ = std::chrono::milliseconds(10);
      } else {
        next_send_try_ = Clock::now() + send_backoff_;
        send_backoff_ = std::min(send_backoff_ * 2, std::chrono::milliseconds(1000));
      }
    }
  }

  // Newest weights first (the SUB socket keeps only the latest frame).
  void follow_weights() {
    const auto w = weights_sub_.receive(std::chrono::milliseconds(0));
    if (!w) return;
    const transport::Status s = transport::decode_weights(*w, want_, incoming_);
    if (!s) {
      log_ << "[actor " << o_.actor_id << "] ignoring a weights frame: " << s.detail() << "\n";
      return;
    }
    const bool restarted = incoming_.learner_instance() != instance_;
    if (restarted) window_.new_learner();
    if (restarted || incoming_.version() > summary_.weights_version) {
      try {
        policy_ = std::make_unique<policy::Policy>(
            from_wire(incoming_.policy(), "weights v" + std::to_string(incoming_.version())));
        if (restarted) {
          log_ << "[actor " << o_.actor_id << "] the learner restarted (resumed); following its "
               << "weights from version " << incoming_.version() << "\n"
               << std::flush;
        }
        instance_ = incoming_.learner_instance();
        summary_.weights_version = incoming_.version();
        ++summary_.weight_updates;
        builder_.set_policy_version(summary_.weights_version);
      } catch (const std::exception& e) {
        log_ << "[actor " << o_.actor_id << "] ignoring weights: " << e.what() << "\n";
      }
    }
    if (incoming_.learner_instance() == instance_) window_.read_acks(incoming_, o_.actor_id);
  }

  // True when this step waits instead of stepping: the ingest window is full
  // (at most `window_frames` frames the learner has not taken, so it trains
  // on data acted by recent weights), or the learner takes frames slower
  // than this actor makes them (its rate limiter holds ingest, or it is
  // away): then wait instead of stepping on and dropping, so nothing is
  // lost, memory stays bounded by the ring, and on a shared host the CPU
  // goes to the learner.
  bool wait_for_learner() {
    if (window_.must_wait(builder_.next_sequence())) {
      flush();
      ++summary_.window_waits;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return true;
    }
    if (ring_.size() + frames_per_step_ > ring_.capacity()) {
      flush();
      if (ring_.size() + frames_per_step_ > ring_.capacity()) {
        ++summary_.backpressure_waits;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        return true;
      }
    }
    return false;
  }

  void report() {
    summary_.env_steps = collector_.env_steps();
    summary_.episodes = collector_.episodes();
    summary_.episodes_diverged = collector_.diverged_episodes();
    if (collector_.curriculum_raises() > summary_.curriculum_raises) {
      summary_.curriculum_raises = collector_.curriculum_raises();
      summary_.curriculum_level = collector_.curriculum_level();
      log_ << "[actor " << o_.actor_id << "] training curriculum: target orientation at "
           << static_cast<int>(summary_.curriculum_level * 100.0 + 0.5) << " % of its range after "
           << collector_.episodes() << " episodes\n"
           << std::flush;
    }
    metrics_.publish(summary_);
    if (o_.report_seconds <= 0 ||
        std::chrono::duration<double>(Clock::now() - last_report_).count() < o_.report_seconds)
      return;
    last_report_ = Clock::now();
    log_ << "[actor " << o_.actor_id << "] " << collector_.env_steps() << " env steps, "
         << summary_.batches_sent << " batches sent, " << summary_.batches_dropped << " dropped, "
         << summary_.backpressure_waits << " backpressure waits, " << summary_.window_waits
         << " window waits, " << collector_.diverged_episodes() << " of " << collector_.episodes()
         << " episodes diverged, weights version " << summary_.weights_version << "\n"
         << std::flush;
  }

  // Last chance for what is queued; the learner may already be gone.
  void drain() {
    const auto deadline = Clock::now() + std::chrono::milliseconds(500);
    while (!ring_.empty() && Clock::now() < deadline) {
      if (push_.send(ring_.front(), std::chrono::milliseconds(50)) ==
          transport::SendResult::kSent) {
        ring_.pop();
        ++summary_.batches_sent;
      }
    }
  }

  const ActorServiceOptions& o_;
  ActorMetrics& metrics_;
  std::ostream& log_;
  transport::Subscriber& weights_sub_;
  actors::Collector& collector_;
  const transport::Expectations want_;
  const int obs_dim_, act_dim_;
  ActorSummary summary_;
  std::unique_ptr<policy::Policy> policy_;
  policy::PolicyWorkspace ws_;
  std::uint64_t instance_;
  transport::TransitionBatchBuilder builder_;
  transport::PushSender push_;
  const std::size_t frames_per_step_;
  FrameRing ring_;
  IngestWindow window_;
  BatchSink sink_;
  const bool held_;
  proto::PolicyWeights incoming_;
  Clock::time_point next_send_try_ = Clock::now();
  std::chrono::milliseconds send_backoff_{10};
  Clock::time_point last_report_ = Clock::now();
};

}  // namespace

ActorSummary run_actor(const ActorServiceOptions& o) {
  std::ostream& log = o.log ? *o.log : std::cerr;
  if (o.batch_transitions < 1 || o.queue_frames < 1)
    throw std::invalid_argument("actor batch_transitions and queue_frames must be >= 1");
  if (o.batch_transitions > transport::kMaxBatchTransitions)
    throw std::invalid_argument("actor batch_transitions must be at most " +
                                std::to_string(transport::kMaxBatchTransitions) +
                                " (the learner refuses larger batches), got " +
                                std::to_string(o.batch_transitions));
  if (o.fleet_size < 1)
    throw std::invalid_argument("actor fleet size must be >= 1, got " +
                                std::to_string(o.fleet_size));
  metrics::MetricsRegistry registry;
  ActorMetrics actor_metrics(registry);
  std::optional<metrics::MetricsHttpServer> http;
  if (o.metrics_port >= 0) {
    metrics::MetricsServerOptions m;
    m.host = o.metrics_host;
    m.port = static_cast<std::uint16_t>(o.metrics_port);
    m.allow_remote = o.metrics_allow_remote;
    // A loop turn takes milliseconds (waits included); 30 s without one is a hang.
    m.unhealthy = [&actor_metrics] {
      return actor_metrics.joined.load() ? actor_metrics.heartbeat.stalled(30.0, "the actor's loop")
                                         : std::string();
    };
    m.not_ready = [&actor_metrics] {
      return actor_metrics.joined.load() ? std::string()
                                         : std::string("not joined to the learner yet");
    };
    http.emplace(registry, m);
    log << "[actor " << o.actor_id << "] metrics " << http->url() << "\n" << std::flush;
    if (o.on_metrics_url) o.on_metrics_url(http->url());
  }
  transport::Context context;
  // Subscribe before joining: no version published after the join is missed.
  transport::Subscriber weights_sub(context, o.learner.broadcast, true, o.socket);
  detail::LearnerJoin join(o, context, log);
  const std::optional<detail::DiscoveredRun> run = join.discover();
  if (!run) return {};
  actors::Collector collector(run->config.scenario, run->config.collector);
  const std::optional<proto::JoinReply> joined =
      join.join(static_cast<std::uint32_t>(collector.observation_size()),
                static_cast<std::uint32_t>(collector.action_size()));
  if (!joined) return {};
  log << "[actor " << o.actor_id << "] joined run " << joined->run_id() << " with weights version "
      << joined->weights().version() << ": " << collector.envs() << " envs of "
      << run->config.scenario.name << ", random warm-up " << run->config.collector.random_steps
      << " env steps (1/" << o.fleet_size << " of the " << run->warmup_left
      << " the run has left)\n"
      << std::flush;
  ActorLoop loop(o, context, weights_sub, run->config, collector, join.expectations(), *joined,
                 actor_metrics, log);
  actor_metrics.joined.store(true);
  return loop.run();
}

}  // namespace freefloat::services
