// Private to services: the learner's side of the run's evaluations (the
// evaluator's reports, recorded by the learner loop): the best-snapshot
// answer, the newest evaluation in RUN_DIR/eval/ and the eval gauges.
#pragma once

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/proto/cluster.pb.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

namespace freefloat::services {

// A snapshot request for the run's best (snapshots/best, kept by the
// evaluator): the file and its version, or why not. The version comes from
// the file itself, not best.json, which the evaluator writes just after it.
void answer_best_snapshot(const proto::SnapshotRequest& request, const std::string& run_dir,
                          proto::Reply& reply);

// The newest RUN_DIR/eval/policy-<N>.json with N > `after`, parsed; nullopt
// if none (or it does not parse yet: it is written atomically, so that means
// not ours).
std::optional<std::pair<std::uint64_t, nlohmann::json>> newest_evaluation(
    const std::string& run_dir, std::uint64_t after);

// The newest evaluation recorded (the evaluator's reports), as gauges.
class EvaluationGauges {
 public:
  explicit EvaluationGauges(metrics::MetricsRegistry& m)
      : version_(m.gauge("freefloat_eval_policy_version",
                         "Weights version of the newest evaluated snapshot.")),
        success_(m.gauge("freefloat_eval_success_ratio",
                         "Success rate of the newest evaluated snapshot (spec §6).")),
        capture_avoid_(m.gauge("freefloat_eval_capture_avoid_ratio",
                               "Capture + avoid rate of the newest evaluation.")),
        min_d_(m.gauge("freefloat_eval_min_distance_meters",
                       "Mean over episodes of min d, newest evaluation.")),
        min_theta_(m.gauge("freefloat_eval_min_orientation_degrees",
                           "Mean over episodes of min theta, newest evaluation.")),
        episodes_(m.gauge("freefloat_eval_episodes", "Episodes in the newest evaluation suite.")),
        diverged_(m.gauge("freefloat_eval_diverged_episodes",
                          "Episodes of the newest evaluation cut short by a physics divergence.")) {
  }

  // What the run directory already holds (a resumed run's newest evaluation).
  void load_newest(const std::string& run_dir) {
    const auto e = newest_evaluation(run_dir, seen_);
    if (!e) return;
    const nlohmann::json& j = e->second;
    set(e->first, j.value("success_rate", 0.0), j.value("capture_avoid_rate", 0.0),
        j.value("min_d_mean", 0.0), j.value("min_theta_deg_mean", 0.0), j.value("episodes", 0.0),
        j.value("diverged_episodes", 0.0));
  }
  void record(std::uint64_t version, const evaluator::EvalSummary& e) {
    if (version < seen_) return;  // an older snapshot scored late: the newest stays shown
    set(version, e.success_rate, e.capture_avoid_rate, e.min_d_mean, e.min_theta_deg_mean,
        e.episodes, e.diverged_episodes);
  }
  std::uint64_t version_seen() const { return seen_; }
  double success() const { return success_.value(); }

 private:
  metrics::Gauge& version_;
  metrics::Gauge& success_;
  metrics::Gauge& capture_avoid_;
  metrics::Gauge& min_d_;
  metrics::Gauge& min_theta_;
  metrics::Gauge& episodes_;
  metrics::Gauge& diverged_;
  std::uint64_t seen_ = 0;

  void set(std::uint64_t version, double success, double capture_avoid, double min_d,
           double min_theta, double episodes, double diverged) {
    seen_ = version;
    version_.set(static_cast<double>(version));
    success_.set(success);
    capture_avoid_.set(capture_avoid);
    min_d_.set(min_d);
    min_theta_.set(min_theta);
    episodes_.set(episodes);
    diverged_.set(diverged);
  }
};

}  // namespace freefloat::services
