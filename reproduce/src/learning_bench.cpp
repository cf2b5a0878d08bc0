#include "freefloat/reproduce/learning_bench.hpp"

#include "freefloat/reproduce/reproduce.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <stdexcept>

namespace freefloat::reproduce {

namespace {

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

struct Spread {
  double mean = 0.0, min = 0.0, max = 0.0;
};

Spread spread(const std::vector<double>& v) {
  if (v.empty()) return {};
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()), *lo, *hi};
}

}  // namespace

LearningBenchSummary run_learning_bench(const LearningBenchOptions& options, std::ostream& out) {
  if (options.case_name.empty()) {
    throw std::invalid_argument(
        "bench learning needs --case NAME (a reproduction case or a .yaml)");
  }
  if (options.seeds < 1) {
    throw std::invalid_argument("--seeds must be >= 1, got " + std::to_string(options.seeds));
  }
  if (options.max_env_steps < 0) {
    throw std::invalid_argument("--max-env-steps must be >= 0");
  }
  const std::vector<CaseInfo> cases = select_cases({options.case_name});
  if (cases.size() != 1) {
    throw std::invalid_argument("bench learning takes one case, '" + options.case_name +
                                "' names " + std::to_string(cases.size()));
  }
  std::ostream& log = options.log ? *options.log : std::cerr;
  std::vector<double> best, final_rate;
  LearningBenchSummary summary;
  for (int k = 0; k < options.seeds; ++k) {
    const std::uint64_t seed = options.first_seed + static_cast<std::uint64_t>(k);
    ReproduceOptions r;
    r.cases = {options.case_name};
    r.budget_minutes = options.minutes;
    r.run_root =
        (std::filesystem::path(options.run_root) / ("seed-" + std::to_string(seed))).string();
    r.binary = options.binary;
    r.eval_episodes = options.eval_episodes;
    r.best_eval_seed = options.suite_seed;
    r.actors = options.actors;
    r.overlay = options.overlay;
    r.log = &log;
    r.train_args = {"--seed", std::to_string(seed), "--no-report"};
    if (options.max_env_steps > 0) {
      r.train_args.push_back("--max-env-steps");
      r.train_args.push_back(std::to_string(options.max_env_steps));
    }
    if (options.single_process) r.train_args.push_back("--single-process");
    const CaseOutcome o = run_reproduction(r).at(0);
    nlohmann::json line = {{"bench", "learning"},
                           {"case", cases[0].name},
                           {"seed", seed},
                           {"ok", o.ok},
                           {"minutes", options.minutes},
                           {"max_env_steps", options.max_env_steps},
                           {"mode", options.single_process ? "single-process" : "cluster"},
                           {"overlay", o.overlay.empty() ? nullptr : nlohmann::json(o.overlay)},
                           {"suite_seed", options.suite_seed},
                           {"suite_episodes", options.eval_episodes},
                           {"run_dir", o.run_dir},
                           {"wall_seconds", o.wall_seconds}};
    if (!o.ok) {
      line["error"] = o.error;
      ++summary.failed;
    } else {
      ++summary.runs;
      line["final_success_pct"] = finite_or_null(o.final_fresh_success);
      line["final_final_d_mean_m"] = finite_or_null(o.final_fresh_final_d_mean);
      line["best_success_pct"] = o.best_success < 0 ? nullptr : nlohmann::json(o.best_success);
      line["best_final_d_mean_m"] =
          o.best_success < 0 ? nullptr : nlohmann::json(o.best_final_d_mean);
      line["best_policy_version"] = o.best_version;
      line["min_d_m"] = finite_or_null(o.min_d);
      line["min_theta_deg"] = finite_or_null(o.min_theta_deg);
      line["env_steps"] = o.env_steps;
      line["updates"] = o.updates;
      line["first_success_episodes"] =
          o.first_success_episodes < 0 ? nullptr : nlohmann::json(o.first_success_episodes);
      final_rate.push_back(o.final_fresh_success);
      // A run without a best record (no evaluation finished) has only its final snapshot.
      best.push_back(o.best_success < 0 ? o.final_fresh_success : o.best_success);
    }
    out << line.dump() << "\n" << std::flush;
  }
  const Spread b = spread(best), f = spread(final_rate);
  summary.best_success_mean = b.mean;
  summary.best_success_min = b.min;
  summary.best_success_max = b.max;
  summary.final_success_mean = f.mean;
  summary.final_success_min = f.min;
  summary.final_success_max = f.max;
  nlohmann::json s = {{"bench", "learning"},
                      {"summary", true},
                      {"case", cases[0].name},
                      {"seeds", options.seeds},
                      {"first_seed", options.first_seed},
                      {"runs", summary.runs},
                      {"failed", summary.failed},
                      {"minutes", options.minutes},
                      {"mode", options.single_process ? "single-process" : "cluster"},
                      {"suite_seed", options.suite_seed},
                      {"suite_episodes", options.eval_episodes}};
  if (summary.runs > 0) {
    s["best_success_pct"] = {{"mean", b.mean}, {"min", b.min}, {"max", b.max}};
    s["final_success_pct"] = {{"mean", f.mean}, {"min", f.min}, {"max", f.max}};
  }
  out << s.dump() << "\n" << std::flush;
  return summary;
}

}  // namespace freefloat::reproduce
