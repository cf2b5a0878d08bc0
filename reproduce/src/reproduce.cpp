#include "freefloat/reproduce/reproduce.hpp"

#include "embedded_configs.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/child_process.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/report/report.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace freefloat::reproduce {

namespace fs = std::filesystem;

namespace {

Reference ref(double success, double capture_avoid, double min_d, double min_theta, double episodes,
              double cpu, std::string source) {
  Reference r;
  r.success = success;
  r.capture_avoid = capture_avoid;
  r.min_d = min_d;
  r.min_theta_deg = min_theta;
  r.episodes = episodes;
  r.cpu_seconds = cpu;
  r.source = std::move(source);
  return r;
}

// Groups of --cases.
const std::vector<std::pair<std::string, std::string>>& groups() {
  static const std::vector<std::pair<std::string, std::string>> g = {
      {"table5.5", "s5.3."}, {"s5.3", "s5.3."},     {"s5.4", "s5.4."},
      {"s6.2", "s6.2."},     {"table6.7", "s6.3."}, {"s6.3", "s6.3."}};
  return g;
}

std::string fmt(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}
std::string ref_cell(double v, int digits, const char* unit = "") {
  return v < 0 ? "—" : fmt(v, digits) + unit;
}

std::string config_text(const CaseInfo& c, const std::string& dir) {
  if (!c.config_file.empty()) return common::read_file(c.config_file);
  if (!dir.empty()) {
    const fs::path p = fs::path(dir) / (c.name + ".yaml");
    if (!fs::exists(p)) {
      throw std::invalid_argument("reproduction config " + p.string() + " not found (case '" +
                                  c.name + "', --configs " + dir + ")");
    }
    return common::read_file(p.string());
  }
  for (const auto& [stem, text] : detail::reproduce_configs()) {
    if (stem == c.name) return text;
  }
  throw std::logic_error("no embedded config configs/reproduce/" + c.name +
                         ".yaml: re-run CMake after adding it");
}

std::string tail_of(const std::string& path, std::size_t chars) {
  std::string text;
  try {
    text = common::read_file(path);
  } catch (const std::exception&) {
    return "";
  }
  if (text.size() > chars) text = "..." + text.substr(text.size() - chars);
  return text;
}

void fill_from_run(CaseOutcome& o, const ReproduceOptions& options, std::ostream& log) {
  report::ReportOptions ro;
  ro.eval_episodes = options.eval_episodes;
  const report::ReportFiles files = report::write_run_report(o.run_dir, "", ro);
  o.report = files.html;
  const auto& e = files.evaluation;
  o.eval_episodes = e.episodes;
  o.success = 100.0 * e.success_rate;
  o.capture_avoid = 100.0 * e.capture_avoid_rate;
  o.min_d_mean = e.min_d_mean;
  o.min_theta_deg_mean = e.min_theta_deg_mean;
  o.min_d = INFINITY;
  o.min_theta_deg = INFINITY;
  for (const auto& r : e.results) {
    o.min_d = std::min(o.min_d, r.min_d);
    o.min_theta_deg = std::min(o.min_theta_deg, r.min_theta * 180.0 / 3.14159265358979323846);
  }
  const training::TrainConfig config =
      training::load_train_config((fs::path(o.run_dir) / "config.yaml").string());
  const double episode_steps = std::max(1, config.scenario.episode_steps);
  const auto snapshot =
      policy::load_snapshot((fs::path(o.run_dir) / "snapshots" / "latest").string());
  o.env_steps = static_cast<long long>(snapshot.metadata.env_steps);
  o.updates = static_cast<long long>(snapshot.metadata.training_step);
  o.episodes = static_cast<double>(o.env_steps) / episode_steps;
  if (const auto steps = training::first_successful_evaluation(o.run_dir))
    o.first_success_episodes = static_cast<double>(*steps) / episode_steps;
  evaluator::SuiteOptions fresh_suite;
  fresh_suite.episodes = options.eval_episodes;
  fresh_suite.seed = options.best_eval_seed;
  {
    const evaluator::EvalSummary f =
        evaluator::evaluate(policy::Policy(snapshot), config.scenario, fresh_suite);
    o.final_fresh_success = 100.0 * f.success_rate;
    o.final_fresh_final_d_mean = f.final_d_mean;
  }
  try {
    if (const auto best = training::read_best_record(o.run_dir)) {
      o.best_training_success = 100.0 * best->eval.success_rate;
      o.best_training_episodes = best->eval.episodes;
      const policy::Policy best_policy(
          policy::load_snapshot((fs::path(o.run_dir) / "snapshots" / "best").string()));
      const evaluator::EvalSummary b =
          evaluator::evaluate(best_policy, config.scenario, fresh_suite);
      o.best_success = 100.0 * b.success_rate;
      o.best_capture_avoid = 100.0 * b.capture_avoid_rate;
      o.best_final_d_mean = b.final_d_mean;
      o.best_version = best->policy_version;
    }
  } catch (const std::exception& e) {
    log << "[reproduce]   note: the best snapshot was not scored: " << e.what() << "\n";
  }
  for (const auto& m : files.messages) log << "[reproduce]   note: " << m << "\n";
  o.ok = true;
}

}  // namespace

std::vector<CaseInfo> reproduction_cases() {
  // Figures: spec §6 and the dissertation's Table 5.5, §5.4.1-5.4.3 text,
  // §6.2.1-6.2.2 text and Table 6.7 (min d / min ϑ as the dissertation reports them).
  return {
      {"s5.3.1-reach",
       "§5.3.1",
       "6-DOF reach, no velocity penalty",
       ref(-1, -1, 0.0513, 7.0795, 2869, 58136, "Table 5.5 case 1"),
       "learning-aids",
       {}},
      {"s5.3.2-reach-velocity-penalty",
       "§5.3.2",
       "6-DOF reach, velocity penalty p_j 0.005",
       ref(-1, -1, 0.0509, 5.0899, 3072, 52302, "Table 5.5 case 2"),
       "learning-aids",
       {}},
      {"s5.3.3-reach-heavy-coupling",
       "§5.3.3",
       "6-DOF reach, 30 % mass ratio (ffsm6-heavy-coupling), velocity penalty",
       ref(-1, -1, 0.0192, 5.8835, 3751, 51549, "Table 5.5 case 3"),
       "learning-aids",
       {}},
      {"s5.3.4-reach-noisy",
       "§5.3.4",
       "6-DOF reach, Gaussian observation noise (eq. 5.5), "
       "velocity penalty",
       ref(-1, -1, 0.0567, 13.3055, 4567, 103510, "Table 5.5 case 4"),
       "learning-aids",
       {}},
      {"s5.4.1-obstacle",
       "§5.4.1",
       "6-DOF reach past an obstacle, no velocity penalty",
       ref(-1, -1, 0.058, 4.85, 10000, -1, "§5.4.1 text, Fig. 5.35"),
       "learning-aids",
       {}},
      {"s5.4.2-obstacle-velocity-penalty",
       "§5.4.2",
       "obstacle, velocity penalty",
       ref(-1, -1, 0.088, 6.61, 10000, -1, "§5.4.2 text, Fig. 5.39"),
       "learning-aids",
       {}},
      {"s5.4.3-obstacle-noisy",
       "§5.4.3",
       "obstacle, uniform observation noise (eq. 5.6), velocity penalty",
       ref(-1, -1, 0.048, 7.79, 10000, -1, "§5.4.3 text, Fig. 5.43"),
       "learning-aids",
       {}},
      {"s6.2.1-random-target",
       "§6.2.1",
       "random target positions",
       ref(72, -1, 0.0214, 0.898, 10000, 45 * 3600.0, "§6.2.1 text (45 h), Fig. 6.1"),
       "decision-interval-wide",
       {}},
      {"s6.2.2-random-target-orientation",
       "§6.2.2",
       "random target positions and orientations",
       ref(71, -1, 0.0161, 3.2838, 15000, -1, "§6.2.2 text, Fig. 6.5"),
       "decision-interval-wide",
       {}},
      {"s6.3.1-random-joints",
       "§6.3.1",
       "random start joints (Table 6.7 normal)",
       ref(94, 40, 0.0031, 4.4, 10000, -1, "Table 6.7 row 1"),
       "decision-interval",
       {}},
      {"s6.3.1-random-joints-velocity-penalty",
       "§6.3.1",
       "random joints, velocity penalty",
       ref(98, 63, 0.011, 4.3, 10000, -1, "Table 6.7 row 2"),
       "decision-interval",
       {}},
      {"s6.3.1-random-joints-noisy",
       "§6.3.1",
       "random joints, noise + velocity penalty",
       ref(87, 50, 0.0038, 2.23, 10000, -1, "Table 6.7 row 3"),
       "decision-interval",
       {}},
      {"s6.3.2-random-joints-obstacle",
       "§6.3.2",
       "random joints and obstacle",
       ref(97, 86, 0.0061, 3.035, 10000, -1, "Table 6.7 row 4"),
       "decision-interval",
       {}},
      {"s6.3.2-random-joints-obstacle-velocity-penalty",
       "§6.3.2",
       "random joints and obstacle, velocity penalty",
       ref(97, 88, 0.0067, 2.093, 10000, -1, "Table 6.7 row 5"),
       "decision-interval",
       {}},
      {"s6.3.2-random-joints-obstacle-noisy",
       "§6.3.2",
       "random joints and obstacle, noise + velocity penalty",
       ref(100, 89, 0.0072, 2.6, 10000, -1, "Table 6.7 row 6"),
       "decision-interval",
       {}},
      {"s6.3.3-random-all",
       "§6.3.3",
       "random joints, obstacle and target",
       ref(86, 82, 0.008, 3.13, 10000, -1, "Table 6.7 row 7"),
       "decision-interval-wide",
       {}},
      {"s6.3.3-random-all-velocity-penalty",
       "§6.3.3",
       "random all, velocity penalty",
       ref(97, 86, 0.0094, 6.98, 10000, -1, "Table 6.7 row 8"),
       "decision-interval-wide",
       {}},
      {"s6.3.3-random-all-noisy",
       "§6.3.3",
       "random all, noise + velocity penalty",
       ref(75, 60, 0.0085, 2.317, 15000, -1, "Table 6.7 row 9, Fig. 6.32"),
       "decision-interval-wide",
       {}},
  };
}

std::vector<CaseInfo> select_cases(const std::vector<std::string>& names) {
  const auto all = reproduction_cases();
  std::vector<bool> chosen(all.size(), false);
  std::vector<CaseInfo> files;  // cases given as config files
  for (const auto& raw : names) {
    std::stringstream split(raw);
    std::string name;
    while (std::getline(split, name, ',')) {
      if (name.empty()) continue;
      if (name.size() > 5 && name.compare(name.size() - 5, 5, ".yaml") == 0) {
        if (!fs::is_regular_file(name)) {
          throw std::invalid_argument("case config file '" + name + "' not found");
        }
        const std::string stem = fs::path(name).stem().string();
        bool seen = false;
        for (const auto& f : files) seen = seen || f.config_file == name;
        if (!seen) files.push_back({stem, "", "config " + name, Reference{}, "", name});
        continue;
      }
      bool matched = false;
      std::string prefix;
      if (name == "all") {
        prefix = "s";
      } else {
        for (const auto& [group, p] : groups()) {
          if (group == name) prefix = p;
        }
      }
      for (std::size_t i = 0; i < all.size(); ++i) {
        if (all[i].name == name || (!prefix.empty() && all[i].name.rfind(prefix, 0) == 0)) {
          chosen[i] = true;
          matched = true;
        }
      }
      if (!matched) {
        std::string allowed = "all";
        for (const auto& [group, p] : groups()) allowed += ", " + group;
        for (const auto& c : all) allowed += ", " + c.name;
        throw std::invalid_argument("unknown reproduction case '" + name +
                                    "'; allowed: " + allowed);
      }
    }
  }
  std::vector<CaseInfo> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (chosen[i]) out.push_back(all[i]);
  }
  out.insert(out.end(), files.begin(), files.end());
  if (out.empty()) throw std::invalid_argument("no reproduction case selected (--cases LIST)");
  return out;
}

std::vector<std::string> overlay_names() {
  std::vector<std::string> names;
  for (const auto& [stem, text] : detail::reproduce_overlays()) names.push_back(stem);
  return names;
}

std::string overlay_for(const CaseInfo& info, const std::string& choice) {
  if (choice == kNoOverlay) return "";
  return choice.empty() ? info.method : choice;
}

std::pair<std::string, std::string> resolve_overlay(const std::string& name_or_path) {
  if (name_or_path.find('/') != std::string::npos || name_or_path.ends_with(".yaml")) {
    if (!fs::exists(name_or_path))
      throw std::runtime_error("--overlay " + name_or_path + ": no such file");
    return {name_or_path, common::read_file(name_or_path)};
  }
  for (const auto& [stem, text] : detail::reproduce_overlays()) {
    if (stem == name_or_path) return {"configs/reproduce/overlays/" + stem + ".yaml", text};
  }
  std::string known;
  for (const auto& n : overlay_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("--overlay " + name_or_path +
                              ": no such built-in overlay (built-in: " + known +
                              "; or give a file path)");
}

namespace {

// A built-in overlay by its name, a file by its path, none as "none".
std::string method_label(const std::string& overlay_source) {
  const std::string builtin = "configs/reproduce/overlays/";
  if (overlay_source.empty()) return kNoOverlay;
  if (overlay_source.rfind(builtin, 0) == 0 && overlay_source.ends_with(".yaml"))
    return overlay_source.substr(builtin.size(), overlay_source.size() - builtin.size() - 5);
  return overlay_source;
}

}  // namespace

std::string results_markdown(const std::vector<CaseOutcome>& outcomes,
                             const TableContext& context) {
  std::ostringstream md;
  md << "Budget " << fmt(context.budget_minutes, 2)
     << " min of wall-clock training per case. Configs: configs/reproduce/<case>.yaml"
     << (context.overlay == kNoOverlay ? std::string(" as they are (the spec's settings)")
         : context.overlay.empty()
             ? std::string(" with the overlay of the method column laid over each (built-in: "
                           "configs/reproduce/overlays/<method>.yaml; its header says what it "
                           "changes from the case)")
             : " with the overlay " + context.overlay +
                   " laid over each (its header says what it changes from the case)")
     << ". Ours: the final snapshot on the final seeded suite; min d / min ϑ: the smallest over "
        "the suite's episodes (mean of the per-episode minima in brackets); best snapshot: "
        "RUN_DIR/snapshots/best (picked by the run's own evaluations during training) scored on "
        "a fresh suite of as many episodes, seed "
     << context.best_eval_seed
     << ", success % / capture+avoid %, and the final snapshot on that same suite. "
        "Dissertation: spec §6 and the source named per "
        "row.\n\n";
  md << "| case | section | method | ours: success % | ours: capture+avoid % | ours: min d (m) | "
        "ours: "
        "min ϑ (°) | ours: best snapshot % | ours: final snapshot, fresh suite % | env steps | "
        "episodes | wall s | diss.: success % "
        "| diss.: capture+avoid % | diss.: min d (m) | diss.: min ϑ (°) | diss.: episodes | "
        "diss.: CPU s | source |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& o : outcomes) {
    const auto& r = o.info.reference;
    md << "| " << o.info.name << " | " << o.info.section << " | " << method_label(o.overlay)
       << " | ";
    if (o.ok) {
      md << fmt(o.success, 0) << " | " << fmt(o.capture_avoid, 0) << " | " << fmt(o.min_d, 4)
         << " (" << fmt(o.min_d_mean, 3) << ") | " << fmt(o.min_theta_deg, 2) << " ("
         << fmt(o.min_theta_deg_mean, 1) << ") | "
         << (o.best_success < 0 ? std::string("—")
                                : fmt(o.best_success, 0) + " / " + fmt(o.best_capture_avoid, 0))
         << " | " << (o.final_fresh_success < 0 ? std::string("—") : fmt(o.final_fresh_success, 0))
         << " | " << o.env_steps << " | " << fmt(o.episodes, 0) << " | " << fmt(o.wall_seconds, 0)
         << " | ";
    } else {
      md << "failed: " << o.error.substr(0, 120) << " | | | | | | | | " << fmt(o.wall_seconds, 0)
         << " | ";
    }
    md << ref_cell(r.success, 0) << " | " << ref_cell(r.capture_avoid, 0) << " | "
       << ref_cell(r.min_d, 4) << " | " << ref_cell(r.min_theta_deg, 2) << " | "
       << ref_cell(r.episodes, 0) << " | " << ref_cell(r.cpu_seconds, 0) << " | " << r.source
       << " |\n";
  }
  return md.str();
}

std::string results_json(const std::vector<CaseOutcome>& outcomes, const TableContext& context) {
  nlohmann::json rows = nlohmann::json::array();
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  const auto refnum = [](double v) { return v < 0 ? nlohmann::json() : nlohmann::json(v); };
  for (const auto& o : outcomes) {
    const auto& r = o.info.reference;
    rows.push_back(
        {{"case", o.info.name},
         {"section", o.info.section},
         {"title", o.info.title},
         {"ok", o.ok},
         {"error", o.error},
         {"run_dir", o.run_dir},
         {"config", o.config_path},
         {"overlay", o.overlay.empty() ? nlohmann::json() : nlohmann::json(o.overlay)},
         {"report", o.report},
         {"ours",
          {{"success_pct", num(o.success)},
           {"capture_avoid_pct", num(o.capture_avoid)},
           {"min_d", num(o.min_d)},
           {"min_theta_deg", num(o.min_theta_deg)},
           {"min_d_mean", num(o.min_d_mean)},
           {"min_theta_deg_mean", num(o.min_theta_deg_mean)},
           {"eval_episodes", o.eval_episodes},
           {"env_steps", o.env_steps},
           {"episodes", num(o.episodes)},
           {"first_success_episodes", refnum(o.first_success_episodes)},
           {"wall_seconds", num(o.wall_seconds)},
           {"best_training_success_pct", refnum(o.best_training_success)},
           {"best_training_eval_episodes", o.best_training_episodes},
           {"best_snapshot", o.best_success < 0
                                 ? nlohmann::json()
                                 : nlohmann::json({{"policy_version", o.best_version},
                                                   {"suite_seed", context.best_eval_seed},
                                                   {"success_pct", o.best_success},
                                                   {"capture_avoid_pct", o.best_capture_avoid},
                                                   {"final_d_mean", o.best_final_d_mean}})},
           {"final_snapshot_fresh_suite",
            o.final_fresh_success < 0
                ? nlohmann::json()
                : nlohmann::json({{"suite_seed", context.best_eval_seed},
                                  {"success_pct", o.final_fresh_success},
                                  {"final_d_mean", o.final_fresh_final_d_mean}})},
           {"updates", o.updates}}},
         {"dissertation",
          {{"success_pct", refnum(r.success)},
           {"capture_avoid_pct", refnum(r.capture_avoid)},
           {"min_d", refnum(r.min_d)},
           {"min_theta_deg", refnum(r.min_theta_deg)},
           {"episodes", refnum(r.episodes)},
           {"cpu_seconds", refnum(r.cpu_seconds)},
           {"source", r.source}}}});
  }
  // One overlay for every row is named at the top too.
  nlohmann::json common_overlay;
  if (!outcomes.empty() &&
      std::all_of(outcomes.begin(), outcomes.end(),
                  [&](const CaseOutcome& o) { return o.overlay == outcomes.front().overlay; }) &&
      !outcomes.front().overlay.empty())
    common_overlay = outcomes.front().overlay;
  return nlohmann::json({{"budget_minutes", context.budget_minutes},
                         {"overlay", common_overlay},
                         {"cases", rows}})
      .dump(1);
}

namespace {

// The case's config with its overlay (source, text) laid over it, if any.
std::string case_config_text(const CaseInfo& info,
                             const std::pair<std::string, std::string>& overlay,
                             const std::string& configs_dir) {
  std::string text = config_text(info, configs_dir);
  if (!overlay.first.empty()) {
    const std::string case_source =
        info.config_file.empty() ? "configs/reproduce/" + info.name + ".yaml" : info.config_file;
    text = "# " + case_source + " with " + overlay.first +
           " laid over it (freefloat reproduce --overlay; docs/results.md)\n" +
           common::merge_yaml(text, case_source, overlay.second, overlay.first);
  }
  return text;
}

// Trains one case in its own `freefloat train` and fills `o` from its run;
// throws on a config that cannot run.
void train_case(CaseOutcome& o, const std::string& text, const ReproduceOptions& options,
                const std::string& binary, const std::string& log_path,
                std::chrono::steady_clock::time_point start, std::ostream& log) {
  // Parsed here so a broken config (or a best-snapshot suite that is the
  // run's own) fails before a subprocess is started.
  const training::TrainConfig parsed = training::parse_train_config(text, o.config_path);
  if (options.best_eval_seed == parsed.evaluation.seed) {
    throw std::invalid_argument("--best-eval-seed " + std::to_string(options.best_eval_seed) +
                                " is this case's own evaluation seed (the best snapshot is "
                                "picked on that suite); pick another");
  }
  common::write_file_atomically(o.config_path, text);
  fs::remove_all(o.run_dir);  // a re-run starts clean: old snapshots would be mixed in
  std::vector<std::string> argv = {
      binary,      "train",   "--config",      o.config_path,
      "--run-dir", o.run_dir, "--max-minutes", fmt(options.budget_minutes, 4)};
  if (options.actors > 0) {
    argv.push_back("--actors");
    argv.push_back(std::to_string(options.actors));
  }
  argv.insert(argv.end(), options.train_args.begin(), options.train_args.end());
  const int rc = common::ChildProcess(argv, common::log_to(log_path, false)).wait();
  o.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (rc != 0) {
    o.error = "freefloat train ended with " + common::describe_exit_status(rc) + " (" + log_path +
              "): " + tail_of(log_path, 300);
  } else {
    fill_from_run(o, options, log);
  }
}

void log_outcome(const CaseOutcome& o, std::ostream& log) {
  if (o.ok) {
    log << "[reproduce]   " << o.info.name << ": success " << fmt(o.success, 1)
        << " %, capture+avoid " << fmt(o.capture_avoid, 1) << " %, min d " << fmt(o.min_d, 4)
        << " m, min theta " << fmt(o.min_theta_deg, 2) << " deg, " << o.env_steps
        << " env steps in " << fmt(o.wall_seconds, 0) << " s; report " << o.report << "\n";
  } else {
    log << "[reproduce]   " << o.info.name << " FAILED: " << o.error << "\n";
  }
  log << std::flush;
}

}  // namespace

std::vector<CaseOutcome> run_reproduction(const ReproduceOptions& options) {
  if (!(options.budget_minutes > 0) || !std::isfinite(options.budget_minutes)) {
    throw std::invalid_argument("--budget-minutes must be > 0, got " +
                                std::to_string(options.budget_minutes));
  }
  if (options.eval_episodes < 1) {
    throw std::invalid_argument("--eval-episodes must be >= 1, got " +
                                std::to_string(options.eval_episodes));
  }
  const auto cases = select_cases(options.cases);
  // Each case's overlay (source, text), resolved before anything trains.
  std::vector<std::pair<std::string, std::string>> overlays;
  for (const auto& c : cases) {
    const std::string name = overlay_for(c, options.overlay);
    overlays.push_back(name.empty() ? std::pair<std::string, std::string>{}
                                    : resolve_overlay(name));
  }
  const bool one_overlay = !options.overlay.empty() && options.overlay != kNoOverlay;
  const TableContext context{
      options.budget_minutes,
      one_overlay && !overlays.empty() ? overlays.front().first : options.overlay,
      options.best_eval_seed};
  std::ostream& log = options.log ? *options.log : std::cerr;
  const std::string binary =
      options.binary.empty() ? fs::read_symlink("/proc/self/exe").string() : options.binary;
  std::error_code ec;
  fs::create_directories(options.run_root, ec);
  if (ec) {
    throw std::runtime_error("cannot create the run root '" + options.run_root +
                             "': " + ec.message());
  }
  std::vector<CaseOutcome> outcomes;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    CaseOutcome o;
    o.info = cases[i];
    o.run_dir = (fs::path(options.run_root) / o.info.name).string();
    o.config_path = (fs::path(options.run_root) / (o.info.name + ".yaml")).string();
    const auto& overlay = overlays[i];
    o.overlay = overlay.first;
    const std::string log_path =
        (fs::path(options.run_root) / (o.info.name + ".train.log")).string();
    log << "[reproduce] " << (i + 1) << "/" << cases.size() << " " << o.info.name << " ("
        << (o.info.section.empty() ? "" : o.info.section + ", ") << o.info.title << "), "
        << method_label(o.overlay) << ": training " << options.budget_minutes << " min, log "
        << log_path << "\n"
        << std::flush;
    const auto start = std::chrono::steady_clock::now();
    try {
      const std::string text = case_config_text(o.info, overlay, options.configs_dir);
      train_case(o, text, options, binary, log_path, start, log);
    } catch (const std::exception& e) {
      if (o.wall_seconds == 0.0) {
        o.wall_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      }
      o.ok = false;
      o.error = e.what();
    }
    log_outcome(o, log);
    outcomes.push_back(o);
    common::write_file_atomically((fs::path(options.run_root) / "results.md").string(),
                                  results_markdown(outcomes, context));
    common::write_file_atomically((fs::path(options.run_root) / "results.json").string(),
                                  results_json(outcomes, context) + "\n");
  }
  return outcomes;
}

}  // namespace freefloat::reproduce
