#include "freefloat/services/actor_service.hpp"

#include "freefloat/actors/collector.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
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

}  // namespace

ActorSummary run_actor(const ActorServiceOptions& o) {
  std::ostream& log = o.log ? *o.log : std::cerr;
  if (o.batch_transitions < 1 || o.queue_frames < 1)
    throw std::invalid_argument("actor batch_transitions and queue_frames must be >= 1");
  if (o.fleet_size < 1)
    throw std::invalid_argument("actor fleet size must be >= 1, got " +
                                std::to_string(o.fleet_size));
  transport::Context context;
  // Subscribe before joining: no version published after the join is missed.
  transport::Subscriber weights_sub(context, o.learner.broadcast, true, o.socket);
  transport::RequestClient req(
      context, o.learner.requests,
      {.timeout = std::chrono::milliseconds(1000), .attempts = 1, .socket = o.socket});

  // ---- join -----------------------------------------------------------------
  // Two steps: a discovery join (dims and hash 0: "tell me the run") returns
  // the run's config; the actor resolves it, checks that its own hash of it
  // matches the learner's, and then joins for real with its dims and hash,
  // which the learner checks strictly (transport::decode_request).
  proto::Request join;
  *join.mutable_header() = transport::make_header("", 0);
  join.mutable_join()->set_actor_id(o.actor_id);
  join.mutable_join()->set_pid(static_cast<std::uint32_t>(::getpid()));
  proto::Reply reply;
  std::chrono::milliseconds backoff(100);
  bool warned = false;
  std::string frame;
  // Sends `join` until answered; returns the reply frame validated against
  // `want` (on a kConfigHash/kShape refusal with discovery, the parsed reply).
  const auto ask = [&](const transport::Expectations& want, bool discovery) -> bool {
    while (true) {
      if (stopping(o.stop)) return false;
      transport::encode(join, frame);
      const auto answer = req.request(frame);
      if (!answer) {
        if (!warned)
          log << "[actor " << o.actor_id << "] learner at " << o.learner.requests
              << " does not answer; retrying with back-off"
              << (o.socket.curve_client ? " (with CURVE: is this actor's public key on the "
                                          "learner's --curve-authorized list?)"
                                        : "")
              << "\n"
              << std::flush;
        warned = true;
        std::this_thread::sleep_for(backoff);
        backoff = std::min(backoff * 2, std::chrono::milliseconds(2000));
        continue;
      }
      const transport::Status s = transport::decode_reply(*answer, want, reply);
      const bool parsed_enough = discovery && !s &&
                                 (s.reason() == transport::RejectReason::kConfigHash) &&
                                 reply.has_join();
      if (!s && !parsed_enough && !reply.has_error())
        throw std::runtime_error("learner's join reply is invalid: " + s.detail());
      if (reply.has_error()) {
        throw std::runtime_error("learner refused the join of actor " + std::to_string(o.actor_id) +
                                 ": " + reply.error().message());
      }
      if (!reply.has_join())
        throw std::runtime_error("learner answered the join with something other than a JoinReply");
      return true;
    }
  };
  if (!ask(transport::Expectations{}, true)) return {};
  training::TrainConfig config =
      training::parse_train_config(reply.join().config_yaml(), "the learner's join reply");
  if (wire_config_hash(config) != reply.join().config_hash()) {
    throw std::runtime_error(
        "the learner's config hashes differently here (" + training::config_hash(config) +
        "): the actor and learner binaries differ; run the same freefloat build");
  }
  config.collector.seed = common::derive_seed(reply.join().run_seed(), o.actor_id);
  if (o.envs > 0) config.collector.envs = o.envs;
  // random_steps is the run's total warm-up: each of K actors does its share
  // of what is left (a resumed run, or a late joiner, has done some of it).
  const std::int64_t run_steps = static_cast<std::int64_t>(
      std::min<std::uint64_t>(reply.join().env_steps(), std::uint64_t{1} << 62));
  const std::int64_t warmup_left =
      std::max<std::int64_t>(0, config.collector.random_steps - run_steps);
  config.collector.random_steps = (warmup_left + o.fleet_size - 1) / o.fleet_size;
  config.collector.threads = 1;

  actors::Collector collector(config.scenario, config.collector);
  const int obs_dim = collector.observation_size();
  const int act_dim = collector.action_size();
  const transport::Expectations want{.run_id = reply.join().run_id(),
                                     .config_hash = reply.join().config_hash(),
                                     .obs_dim = static_cast<std::uint32_t>(obs_dim),
                                     .act_dim = static_cast<std::uint32_t>(act_dim)};
  join.mutable_join()->set_obs_dim(want.obs_dim);
  join.mutable_join()->set_act_dim(want.act_dim);
  join.mutable_join()->set_config_hash(want.config_hash);
  *join.mutable_header() = transport::make_header(want.run_id, want.config_hash);
  if (!ask(want, false)) return {};
  const proto::JoinReply joined = reply.join();

  ActorSummary summary;
  std::unique_ptr<policy::Policy> policy =
      std::make_unique<policy::Policy>(from_wire(joined.weights().policy(), "join weights"));
  policy::PolicyWorkspace ws = policy->make_workspace(collector.envs());
  summary.weights_version = joined.weights().version();
  std::uint64_t instance = joined.weights().learner_instance();
  log << "[actor " << o.actor_id << "] joined run " << joined.run_id() << " with weights version "
      << summary.weights_version << ": " << collector.envs() << " envs of " << config.scenario.name
      << ", random warm-up " << config.collector.random_steps << " env steps (1/" << o.fleet_size
      << " of the " << warmup_left << " the run has left)\n"
      << std::flush;

  transport::TransitionBatchBuilder builder(
      transport::make_header(joined.run_id(), joined.config_hash()), o.actor_id,
      static_cast<std::uint32_t>(obs_dim), static_cast<std::uint32_t>(act_dim),
      o.batch_transitions);
  builder.set_policy_version(summary.weights_version);
  // A short libzmq queue on the ingest stream: frames wait in this actor's
  // bounded ring (and the actor waits, below) rather than by the thousand in
  // socket buffers, which are unbounded in bytes and minutes out of date by
  // the time a rate-limited learner reads them.
  transport::SocketOptions ingest_socket = o.socket;
  ingest_socket.send_hwm = std::min(ingest_socket.send_hwm, kIngestHighWaterMark);
  ingest_socket.kernel_send_buffer = kIngestKernelBuffer;
  transport::PushSender push(context, o.learner.ingest, ingest_socket);
  // The most frames one control step can seal: every env ending an episode
  // at once, with its n-step tail and its hindsight copies.
  const std::size_t per_step =
      static_cast<std::size_t>(collector.envs()) *
      static_cast<std::size_t>(config.collector.n_step +
                               config.collector.hindsight_goals * config.scenario.episode_steps);
  const std::size_t frames_per_step = per_step / o.batch_transitions + 2;
  FrameRing ring(std::max(o.queue_frames, 2 * frames_per_step));
  IngestWindow window(o.window_frames);
  const auto seal = [&] {
    if (ring.full()) {
      // Learner away for long: drop the oldest (its sequence number is
      // already spent, so the learner sees the gap).
      ring.pop();
      ++summary.batches_dropped;
    }
    builder.finish(ring.back_slot());
    ring.push();
  };
  BatchSink sink(builder, obs_dim, act_dim, seal);
  proto::PolicyWeights incoming;

  // Held decisions (decision interval > 1): the collector asks for the
  // network's decision and applies the rate feedback itself on every step.
  const bool held = config.collector.decision_interval > 1;
  if (policy->decision_interval() != config.collector.decision_interval) {
    throw std::runtime_error("the learner's weights decide every " +
                             std::to_string(policy->decision_interval()) +
                             " control steps but the run's config says " +
                             std::to_string(config.collector.decision_interval) +
                             " (learner.decision_interval); a learner of another build?");
  }
  const auto act = [&](const envs::RowMatrixXf& obs, envs::RowMatrixXf& actions) {
    // Row-major (envs x obs) has the layout of column-major (obs x envs).
    const Eigen::Map<const Eigen::MatrixXf> in(obs.data(), obs_dim, obs.rows());
    Eigen::Map<Eigen::MatrixXf> out(actions.data(), act_dim, actions.rows());
    if (held) {
      policy->decide_batch(in, out, ws);
    } else {
      policy->act_batch(in, out, ws);
    }
  };

  auto next_send_try = Clock::now();
  std::chrono::milliseconds send_backoff(10);
  auto last_report = Clock::now();
  const auto flush = [&] {
    while (!ring.empty() && Clock::now() >= next_send_try) {
      if (push.try_send(ring.front()) == transport::SendResult::kSent) {
        ring.pop();
        ++summary.batches_sent;
        send_backoff = std::chrono::milliseconds(10);
      } else {
        next_send_try = Clock::now() + send_backoff;
        send_backoff = std::min(send_backoff * 2, std::chrono::milliseconds(1000));
      }
    }
  };

  while (!stopping(o.stop) && (o.max_env_steps <= 0 || collector.env_steps() < o.max_env_steps)) {
    // Newest weights first (the SUB socket keeps only the latest frame).
    if (const auto w = weights_sub.receive(std::chrono::milliseconds(0))) {
      const transport::Status s = transport::decode_weights(*w, want, incoming);
      const bool newer =
          incoming.learner_instance() != instance || incoming.version() > summary.weights_version;
      if (s && incoming.learner_instance() != instance) window.new_learner();
      if (s && newer) {
        try {
          policy = std::make_unique<policy::Policy>(
              from_wire(incoming.policy(), "weights v" + std::to_string(incoming.version())));
          if (incoming.learner_instance() != instance) {
            log << "[actor " << o.actor_id << "] the learner restarted (resumed); following its "
                << "weights from version " << incoming.version() << "\n"
                << std::flush;
          }
          instance = incoming.learner_instance();
          summary.weights_version = incoming.version();
          ++summary.weight_updates;
          builder.set_policy_version(summary.weights_version);
        } catch (const std::exception& e) {
          log << "[actor " << o.actor_id << "] ignoring weights: " << e.what() << "\n";
        }
      } else if (!s) {
        log << "[actor " << o.actor_id << "] ignoring a weights frame: " << s.detail() << "\n";
      }
      if (s && incoming.learner_instance() == instance) window.read_acks(incoming, o.actor_id);
    }
    // Ingest window: at most `window_frames` frames the learner has not
    // taken yet, so it trains on data acted by recent weights (below).
    if (window.must_wait(builder.next_sequence())) {
      flush();
      ++summary.window_waits;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    // Backpressure: while the learner takes frames slower than this actor
    // makes them (its rate limiter holds ingest, or it is away), wait instead
    // of stepping on and dropping: nothing is lost, memory stays bounded by
    // the ring, and on a shared host the CPU goes to the learner.
    if (ring.size() + frames_per_step > ring.capacity()) {
      flush();
      if (ring.size() + frames_per_step > ring.capacity()) {
        ++summary.backpressure_waits;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
    }
    collector.step(act, sink);
    if (builder.full()) seal();
    flush();
    if (o.report_seconds > 0 &&
        std::chrono::duration<double>(Clock::now() - last_report).count() >= o.report_seconds) {
      last_report = Clock::now();
      log << "[actor " << o.actor_id << "] " << collector.env_steps() << " env steps, "
          << summary.batches_sent << " batches sent, " << summary.batches_dropped << " dropped, "
          << summary.backpressure_waits << " backpressure waits, " << summary.window_waits
          << " window waits, " << collector.diverged_episodes() << " of " << collector.episodes()
          << " episodes diverged, weights version " << summary.weights_version << "\n"
          << std::flush;
    }
  }
  summary.env_steps = collector.env_steps();
  summary.episodes = collector.episodes();
  summary.episodes_diverged = collector.diverged_episodes();
  // Last chance for what is queued; the learner may already be gone.
  const auto deadline = Clock::now() + std::chrono::milliseconds(500);
  while (!ring.empty() && Clock::now() < deadline) {
    if (push.send(ring.front(), std::chrono::milliseconds(50)) == transport::SendResult::kSent) {
      ring.pop();
      ++summary.batches_sent;
    }
  }
  log << "[actor " << o.actor_id << "] stopped: " << summary.env_steps << " env steps, "
      << summary.batches_sent << " batches sent, " << summary.batches_dropped << " dropped, "
      << summary.backpressure_waits << " backpressure waits, " << summary.window_waits
      << " window waits, " << summary.episodes_diverged << " of " << summary.episodes
      << " episodes diverged\n"
      << std::flush;
  return summary;
}

}  // namespace freefloat::services
