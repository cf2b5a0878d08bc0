#include "freefloat/services/evaluator_service.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/report/report.hpp"
#include "freefloat/training/run_files.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <stdexcept>
#include <thread>

namespace freefloat::services {

namespace {
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
}  // namespace

EvaluatorSummary run_evaluator(const EvaluatorServiceOptions& o) {
  std::ostream& log = o.log ? *o.log : std::cerr;
  if (!(o.poll_seconds > 0)) throw std::invalid_argument("evaluator poll interval must be > 0 s");
  const fs::path root(o.run_dir);
  const fs::path config_path = root / "config.yaml";
  const fs::path latest = root / "snapshots" / "latest";
  const auto poll = std::chrono::milliseconds(static_cast<std::int64_t>(1000 * o.poll_seconds));
  const auto stopping = [&] { return o.stop && o.stop->load(); };

  // The learner writes config.yaml first; wait for it (the evaluator may start first).
  while (!fs::exists(config_path)) {
    if (stopping()) return {};
    std::this_thread::sleep_for(poll);
  }
  const training::TrainConfig config = training::load_train_config(config_path.string());
  log << "[evaluator] following " << latest.string() << ": " << config.evaluation.episodes
      << " episodes of " << config.scenario.name << " (suite seed " << config.evaluation.seed
      << ") per snapshot\n"
      << std::flush;

  EvaluatorSummary summary;
  // What an earlier evaluator of this run (before a resume) already scored.
  summary.last_version = training::highest_policy_version(root / "eval", ".json");
  if (summary.last_version > 0) {
    log << "[evaluator] snapshots up to version " << summary.last_version
        << " are already evaluated (eval/); following newer ones\n"
        << std::flush;
  }
  fs::file_time_type seen_time{};
  std::string last_error;
  const auto start = Clock::now();
  const auto check_once = [&] {
    std::error_code ec;
    const auto t = fs::last_write_time(latest, ec);
    if (ec || t == seen_time) return;
    policy::PolicySnapshot snapshot;
    try {
      snapshot = policy::parse_snapshot(common::read_file(latest.string()), latest.string());
    } catch (const std::exception& e) {
      // Torn or corrupted: keep the previous good one; log each new cause once.
      if (last_error != e.what()) log << "[evaluator] refusing " << e.what() << "\n" << std::flush;
      last_error = e.what();
      return;
    }
    seen_time = t;
    const std::uint64_t version = snapshot.metadata.policy_version;
    if (version <= summary.last_version) return;
    const evaluator::EvalSummary eval = training::evaluate_snapshot(snapshot, config);
    training::write_evaluation(o.run_dir, version, eval);
    const training::BestUpdate best = training::update_best_snapshot(o.run_dir, snapshot, eval);
    if (!best.replaced_invalid.empty())
      log << "[evaluator] " << best.replaced_invalid << "; replaced\n" << std::flush;
    // The per-snapshot report (docs/reports.md) must never stop evaluation.
    try {
      const report::ReportFiles files = report::write_snapshot_report(o.run_dir, snapshot, eval);
      log << "[evaluator] report: " << files.html << "\n" << std::flush;
    } catch (const std::exception& e) {
      log << "[evaluator] report for policy " << version << " not written: " << e.what() << "\n"
          << std::flush;
    }
    {
      std::ofstream metrics((root / "metrics.jsonl").string(), std::ios::app);
      // One write per line: the learner appends to the same file.
      const std::string line =
          training::evaluation_jsonl(
              version, static_cast<std::int64_t>(snapshot.metadata.env_steps),
              static_cast<std::int64_t>(snapshot.metadata.training_step),
              std::chrono::duration<double>(Clock::now() - start).count(), eval) +
          "\n";
      metrics.write(line.data(), static_cast<std::streamsize>(line.size()));
    }
    ++summary.evaluations;
    summary.last_version = version;
    summary.last_success_rate = eval.success_rate;
    log << "[eval] policy " << version << " at " << snapshot.metadata.env_steps
        << " env steps: success " << std::fixed << std::setprecision(1) << 100.0 * eval.success_rate
        << " %, capture+avoid " << 100.0 * eval.capture_avoid_rate << " %, min d "
        << std::setprecision(3) << eval.min_d_mean << " m, min theta " << std::setprecision(1)
        << eval.min_theta_deg_mean << " deg (" << eval.episodes << " episodes, "
        << eval.diverged_episodes << " diverged)"
        << (best.is_best ? "; best so far (snapshots/best)" : "") << "\n"
        << std::flush;
  };
  while (!stopping()) {
    check_once();
    std::this_thread::sleep_for(poll);
  }
  check_once();  // the final snapshot, if it came in just now
  log << "[evaluator] stopped after " << summary.evaluations << " evaluations\n" << std::flush;
  return summary;
}

}  // namespace freefloat::services
