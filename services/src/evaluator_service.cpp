#include "freefloat/services/evaluator_service.hpp"

#include "evaluation_wire.hpp"

#include "freefloat/metrics/heartbeat.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"

#include <unistd.h>

#include <atomic>
#include <iomanip>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <thread>

namespace freefloat::services {

namespace {

using Clock = std::chrono::steady_clock;

// The evaluator's conversation with the learner: discovery, status,
// snapshot pulls and evaluation reports, all on the request socket.
class Evaluator {
 public:
  explicit Evaluator(const EvaluatorServiceOptions& o)
      : o_(o),
        log_(o.log ? *o.log : std::cerr),
        requests_(context_, o.requests,
                  {.timeout = std::chrono::milliseconds(2000), .attempts = 2, .socket = o.socket}),
        m_evaluations_(registry_.counter("freefloat_evaluator_evaluations_total",
                                         "Snapshots scored on the run's suite.")),
        m_unrecorded_(registry_.counter(
            "freefloat_evaluator_reports_unrecorded_total",
            "Evaluations the learner did not record (refused or not answered; resent).")),
        m_version_(registry_.gauge("freefloat_evaluator_policy_version",
                                   "Version of the newest snapshot scored.")),
        m_success_(registry_.gauge("freefloat_evaluator_success_ratio",
                                   "Its success rate on the suite (0-1).")),
        m_capture_avoid_(registry_.gauge("freefloat_evaluator_capture_avoid_ratio",
                                         "Its capture + avoid rate (0-1).")),
        m_seconds_(registry_.gauge("freefloat_evaluator_evaluation_seconds",
                                   "Wall time of the newest evaluation.")) {
    if (!(o.poll_seconds > 0)) throw std::invalid_argument("evaluator poll interval must be > 0 s");
    if (o.metrics_port >= 0) {
      metrics::MetricsServerOptions m;
      m.host = o.metrics_host;
      m.port = static_cast<std::uint16_t>(o.metrics_port);
      m.allow_remote = o.metrics_allow_remote;
      // One turn is a status poll, or a pull and a whole evaluation.
      m.unhealthy = [this] { return heartbeat_.stalled(kHealthyWithin, "the evaluator's loop"); };
      m.not_ready = [this] {
        return discovered_.load() ? std::string() : std::string("the run is not discovered yet");
      };
      http_.emplace(registry_, m);
      log_ << "[evaluator] metrics " << http_->url() << "\n" << std::flush;
    }
  }

  EvaluatorSummary run() {
    if (!discover()) return summary_;
    discovered_.store(true);
    while (!stopping() && !learner_gone()) {
      heartbeat_.beat();
      follow_once();
      std::this_thread::sleep_for(std::chrono::duration<double>(o_.poll_seconds));
    }
    if (!learner_gone()) follow_once();  // the final snapshot, if it came in just now
    log_ << "[evaluator] stopped after " << summary_.evaluations << " evaluations\n" << std::flush;
    return summary_;
  }

 private:
  bool stopping() const { return o_.stop && o_.stop->load(); }
  bool learner_gone() const {
    return answered_once_ && Clock::now() - last_answer_ > o_.learner_gone_after;
  }

  // The reply to `request`, or nullopt when the learner did not answer.
  // Throws on a reply that does not decode.
  std::optional<proto::Reply> ask(proto::Request& request, bool discovery = false) {
    *request.mutable_header() = transport::make_header(run_id_, config_hash_);
    transport::encode(request, frame_);
    const auto answer = requests_.request(frame_);
    if (!answer) {
      if (!silent_ && !stopping()) {
        log_ << "[evaluator] the learner at " << o_.requests << " does not answer; retrying"
             << (o_.socket.curve_client ? " (with CURVE: is this evaluator's public key on the "
                                          "learner's --curve-authorized list?)"
                                        : "")
             << "\n"
             << std::flush;
      }
      silent_ = true;
      return std::nullopt;
    }
    if (silent_) log_ << "[evaluator] the learner answers again\n" << std::flush;
    silent_ = false;
    answered_once_ = true;
    last_answer_ = Clock::now();
    proto::Reply reply;
    const transport::Expectations want{.run_id = run_id_, .config_hash = config_hash_};
    const transport::Status s = transport::decode_reply(*answer, want, reply);
    // A discovery reply names a config hash this evaluator did not know yet.
    const bool discovery_reply =
        discovery && reply.has_join() && s.reason() == transport::RejectReason::kConfigHash;
    if (!s && !discovery_reply) {
      throw std::runtime_error("the learner's reply is invalid (" +
                               std::string(transport::reason_label(s.reason())) +
                               "): " + s.detail());
    }
    return reply;
  }

  // The run's config from a discovery join; false when stopped first.
  bool discover() {
    proto::Request join;
    join.mutable_join()->set_evaluator(true);
    join.mutable_join()->set_pid(static_cast<std::uint32_t>(::getpid()));
    std::optional<proto::Reply> reply;
    while (!(reply = ask(join, true))) {
      if (stopping()) return false;
      std::this_thread::sleep_for(std::chrono::duration<double>(o_.poll_seconds));
    }
    if (reply->has_error()) {
      throw std::runtime_error("the learner refused the evaluator: " + reply->error().message());
    }
    if (!reply->has_join()) {
      throw std::runtime_error("the learner answered the evaluator's join with something else");
    }
    config_ = training::parse_train_config(reply->join().config_yaml(), "the learner's join reply");
    if (wire_config_hash(config_) != reply->join().config_hash()) {
      throw std::runtime_error(
          "the learner's config hashes differently here (" + training::config_hash(config_) +
          "): the evaluator and learner binaries differ; run the same freefloat build");
    }
    run_id_ = reply->join().run_id();
    config_hash_ = reply->join().config_hash();
    log_ << "[evaluator] run " << run_id_ << " at " << o_.requests << ": "
         << config_.evaluation.episodes << " episodes of " << config_.scenario.name
         << " (suite seed " << config_.evaluation.seed << ") per snapshot\n"
         << std::flush;
    return true;
  }

  // The learner's newest snapshot version, once it has one newer than the
  // last evaluated; nullopt otherwise (or when it does not answer).
  std::optional<std::uint64_t> newer_snapshot() {
    proto::Request request;
    request.mutable_status();
    const auto reply = ask(request);
    if (!reply || !reply->has_status()) return std::nullopt;
    const proto::StatusReply& s = reply->status();
    if (!started_) {
      // What the run scored before this evaluator (a restart) is not redone.
      started_ = true;
      summary_.last_version = s.eval_policy_version();
      if (summary_.last_version > 0) {
        log_ << "[evaluator] snapshots up to version " << summary_.last_version
             << " are already evaluated; following newer ones\n"
             << std::flush;
      }
    }
    if (s.latest_snapshot_version() <= summary_.last_version) return std::nullopt;
    return s.latest_snapshot_version();
  }

  // The newest snapshot, verified as a file would be; nullopt when it cannot be had now.
  std::optional<policy::PolicySnapshot> pull_latest() {
    proto::Request request;
    request.mutable_snapshot()->set_version(0);
    const auto reply = ask(request);
    if (!reply) return std::nullopt;
    if (reply->has_error() || !reply->has_snapshot()) {
      note_once(reply->has_error() ? reply->error().message() : "no snapshot in the reply");
      return std::nullopt;
    }
    const std::string source =
        "the learner's snapshot v" + std::to_string(reply->snapshot().version());
    try {
      return policy::parse_snapshot(reply->snapshot().snapshot_file(), source);
    } catch (const std::exception& e) {
      note_once(std::string("refusing ") + e.what());
      return std::nullopt;
    }
  }

  // Sends the evaluation; false when the learner did not answer (try again later).
  bool report(std::uint64_t version, const evaluator::EvalSummary& eval, std::int64_t env_steps) {
    proto::Request request;
    request.mutable_evaluation()->set_policy_version(version);
    evaluation_to_wire(eval, *request.mutable_evaluation()->mutable_summary());
    const auto reply = ask(request);
    if (!reply) return false;
    if (reply->has_error()) {
      log_ << "[evaluator] the learner did not record the evaluation of policy " << version << ": "
           << reply->error().message() << "\n"
           << std::flush;
      return true;
    }
    const bool best = reply->has_evaluation() && reply->evaluation().is_best();
    log_ << "[eval] policy " << version << " at " << env_steps << " env steps: success "
         << std::fixed << std::setprecision(1) << 100.0 * eval.success_rate << " %, capture+avoid "
         << 100.0 * eval.capture_avoid_rate << " %, min d " << std::setprecision(3)
         << eval.min_d_mean << " m, min theta " << std::setprecision(1) << eval.min_theta_deg_mean
         << " deg (" << eval.episodes << " episodes, " << eval.diverged_episodes << " diverged)"
         << (best ? "; best so far (snapshots/best)" : "") << "\n"
         << std::flush;
    return true;
  }

  void follow_once() {
    if (pending_) {  // a report the learner did not answer: the same again
      if (!report(pending_->version, pending_->eval, pending_->env_steps)) return;
      pending_.reset();
    }
    if (!newer_snapshot()) return;
    const std::optional<policy::PolicySnapshot> snapshot = pull_latest();
    if (!snapshot) return;
    const std::uint64_t version = snapshot->metadata.policy_version;
    if (version <= summary_.last_version) return;
    const auto started = Clock::now();
    const evaluator::EvalSummary eval = training::evaluate_snapshot(*snapshot, config_);
    m_seconds_.set(std::chrono::duration<double>(Clock::now() - started).count());
    m_evaluations_.inc();
    m_version_.set(static_cast<double>(version));
    m_success_.set(eval.success_rate);
    m_capture_avoid_.set(eval.capture_avoid_rate);
    summary_.last_version = version;
    summary_.last_success_rate = eval.success_rate;
    ++summary_.evaluations;
    const auto env_steps = static_cast<std::int64_t>(snapshot->metadata.env_steps);
    if (!report(version, eval, env_steps)) {
      pending_ = Pending{version, eval, env_steps};
      m_unrecorded_.inc();
    }
  }

  // Logs each new cause of a skipped pull once.
  void note_once(const std::string& why) {
    if (why == last_note_) return;
    last_note_ = why;
    log_ << "[evaluator] " << why << "\n" << std::flush;
  }

  struct Pending {
    std::uint64_t version = 0;
    evaluator::EvalSummary eval;
    std::int64_t env_steps = 0;
  };

  const EvaluatorServiceOptions& o_;
  std::ostream& log_;
  transport::Context context_;
  transport::RequestClient requests_;
  std::string frame_;
  std::string run_id_;
  std::uint64_t config_hash_ = 0;
  training::TrainConfig config_;
  EvaluatorSummary summary_;
  std::optional<Pending> pending_;
  std::string last_note_;
  bool started_ = false;
  bool silent_ = false;
  bool answered_once_ = false;
  Clock::time_point last_answer_ = Clock::now();
  static constexpr double kHealthyWithin = 600.0;  // s
  metrics::MetricsRegistry registry_;
  metrics::Counter& m_evaluations_;
  metrics::Counter& m_unrecorded_;
  metrics::Gauge& m_version_;
  metrics::Gauge& m_success_;
  metrics::Gauge& m_capture_avoid_;
  metrics::Gauge& m_seconds_;
  metrics::Heartbeat heartbeat_;
  std::atomic<bool> discovered_{false};
  std::optional<metrics::MetricsHttpServer> http_;
};

}  // namespace

EvaluatorSummary run_evaluator(const EvaluatorServiceOptions& options) {
  Evaluator evaluator(options);
  return evaluator.run();
}

}  // namespace freefloat::services
