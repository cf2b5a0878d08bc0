#include "freefloat/report/report.hpp"

#include "figures.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/evaluator/trace.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/training/train_config.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <stdexcept>

namespace freefloat::report {

namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

const char* noise_name(envs::NoiseKind kind) {
  switch (kind) {
    case envs::NoiseKind::kGaussian:
      return "gaussian (eq. 5.5)";
    case envs::NoiseKind::kUniform:
      return "uniform (eq. 5.6)";
    case envs::NoiseKind::kNone:
      break;
  }
  return "none";
}

void check_options(const ReportOptions& o) {
  if (o.moving_average < 1) {
    throw std::invalid_argument("report moving average must be >= 1 episode, got " +
                                std::to_string(o.moving_average));
  }
  if (o.trace_episode < 0) {
    throw std::invalid_argument("report trace episode must be >= 0, got " +
                                std::to_string(o.trace_episode));
  }
  if (o.eval_episodes < 0) {
    throw std::invalid_argument("report evaluation episodes must be >= 0, got " +
                                std::to_string(o.eval_episodes));
  }
}

nlohmann::json snapshot_json(const policy::PolicySnapshot& s) {
  const auto& m = s.metadata;
  return {{"version", m.policy_version},      {"env_steps", m.env_steps},
          {"training_step", m.training_step}, {"model", m.model_name},
          {"scenario", m.scenario_name},      {"run_id", m.run_id},
          {"config_hash", m.config_hash},     {"created_unix_ms", m.created_unix_ms}};
}

// Everything about one evaluated snapshot; the training section is added by
// the run-level callers.
nlohmann::json snapshot_figures(const policy::PolicySnapshot& snapshot,
                                const envs::ScenarioConfig& scenario,
                                const evaluator::SuiteOptions& suite,
                                const evaluator::EvalSummary& summary, const ReportOptions& o,
                                std::vector<std::string>& messages) {
  nlohmann::json f;
  f["generated_unix_ms"] = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  f["snapshot"] = snapshot_json(snapshot);
  f["scenario"] = {{"name", scenario.name},
                   {"model", scenario.model},
                   {"episode_steps", scenario.episode_steps},
                   {"d0", scenario.reward.d0},
                   {"theta0_deg", scenario.reward.theta0 * kRadToDeg},
                   {"success_needs_orientation", scenario.reward.success_needs_orientation},
                   {"has_obstacle", scenario.has_obstacle},
                   {"p_j", scenario.reward.p_j},
                   {"noise", noise_name(scenario.noise.kind)}};
  f["suite"] = {{"episodes", suite.episodes}, {"seed", suite.seed}};
  f["evaluation"] = nlohmann::json::parse(evaluator::to_json(summary, true));
  f["regions"] = detail::regions_section(summary);
  int index = o.trace_episode;
  if (index >= suite.episodes) {
    messages.push_back("trace episode " + std::to_string(index) + " is outside the suite of " +
                       std::to_string(suite.episodes) + " episodes; episode 0 is shown");
    index = 0;
  }
  const policy::Policy policy(snapshot);
  const evaluator::EpisodeTrace trace = evaluator::trace_episode(policy, scenario, suite, index);
  f["trace"] = nlohmann::json::parse(evaluator::to_json(trace));
  f["base_disturbance"] = detail::base_disturbance(trace);
  return f;
}

std::string json_path_of(const std::string& html) {
  fs::path p(html);
  p.replace_extension(".json");
  return p.string();
}

ReportFiles write_files(nlohmann::json figures, const std::string& title,
                        const std::string& out_html, std::vector<std::string> messages,
                        const evaluator::EvalSummary& evaluation) {
  if (out_html.empty()) throw std::invalid_argument("report output path is empty");
  figures["title"] = title;
  figures["messages"] = messages;
  const fs::path parent = fs::path(out_html).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) {
      throw std::runtime_error("cannot create the report directory '" + parent.string() +
                               "': " + ec.message());
    }
  }
  ReportFiles files;
  files.html = out_html;
  files.json = json_path_of(out_html);
  files.messages = std::move(messages);
  files.evaluation = evaluation;
  common::write_file_atomically(files.json, figures.dump(1) + "\n");
  common::write_file_atomically(files.html, detail::render_html(figures, title));
  return files;
}

std::string default_title(const envs::ScenarioConfig& scenario,
                          const policy::PolicySnapshot& snapshot, const std::string& what) {
  return what + ": " + scenario.name + ", policy " +
         std::to_string(snapshot.metadata.policy_version) + " (" +
         std::to_string(snapshot.metadata.env_steps) + " env steps)";
}

training::TrainConfig load_run_config(const std::string& run_dir) {
  const fs::path config = fs::path(run_dir) / "config.yaml";
  if (!fs::exists(config)) {
    throw std::runtime_error("'" + run_dir +
                             "' is not a run directory: it has no config.yaml (docs/operations.md "
                             "lists the layout)");
  }
  return training::load_train_config(config.string());
}

}  // namespace

ReportFiles write_run_report(const std::string& run_dir, const std::string& out_html,
                             const ReportOptions& options) {
  check_options(options);
  const training::TrainConfig config = load_run_config(run_dir);
  const fs::path latest = fs::path(run_dir) / "snapshots" / "latest";
  if (!fs::exists(latest)) {
    throw std::runtime_error("run directory '" + run_dir + "' has no snapshot yet (" +
                             latest.string() + " is missing): nothing to evaluate");
  }
  const policy::PolicySnapshot snapshot = policy::load_snapshot(latest.string());
  evaluator::SuiteOptions suite;
  suite.episodes = options.eval_episodes > 0 ? options.eval_episodes : config.evaluation.episodes;
  suite.seed = config.evaluation.seed;
  const policy::Policy policy(snapshot);
  const evaluator::EvalSummary summary = evaluator::evaluate(policy, config.scenario, suite);
  std::vector<std::string> messages;
  nlohmann::json f = snapshot_figures(snapshot, config.scenario, suite, summary, options, messages);
  f["kind"] = "run";
  f["run_dir"] = run_dir;
  f["training"] = detail::training_section(run_dir, options.moving_average, messages);
  const std::string out =
      out_html.empty() ? (fs::path(run_dir) / "report.html").string() : out_html;
  const std::string title = options.title.empty()
                                ? default_title(config.scenario, snapshot, "Run report")
                                : options.title;
  return write_files(std::move(f), title, out, std::move(messages), summary);
}

ReportFiles write_snapshot_report(const std::string& run_dir,
                                  const policy::PolicySnapshot& snapshot,
                                  const evaluator::EvalSummary& eval,
                                  const ReportOptions& options) {
  check_options(options);
  const training::TrainConfig config = load_run_config(run_dir);
  evaluator::SuiteOptions suite;
  suite.episodes = eval.episodes > 0 ? eval.episodes : config.evaluation.episodes;
  suite.seed = config.evaluation.seed;
  std::vector<std::string> messages;
  nlohmann::json f = snapshot_figures(snapshot, config.scenario, suite, eval, options, messages);
  f["kind"] = "snapshot";
  f["run_dir"] = run_dir;
  f["training"] = detail::training_section(run_dir, options.moving_average, messages);
  const std::string out = (fs::path(run_dir) / "reports" /
                           ("policy-" + std::to_string(snapshot.metadata.policy_version) + ".html"))
                              .string();
  const std::string title = options.title.empty()
                                ? default_title(config.scenario, snapshot, "Snapshot report")
                                : options.title;
  return write_files(std::move(f), title, out, std::move(messages), eval);
}

ReportFiles write_evaluation_report(const policy::PolicySnapshot& snapshot,
                                    const envs::ScenarioConfig& scenario,
                                    const evaluator::SuiteOptions& suite,
                                    const evaluator::EvalSummary& summary,
                                    const std::string& out_html, const ReportOptions& options) {
  check_options(options);
  std::vector<std::string> messages;
  nlohmann::json f = snapshot_figures(snapshot, scenario, suite, summary, options, messages);
  f["kind"] = "evaluation";
  f["run_dir"] = nullptr;
  f["training"] = nullptr;
  messages.push_back("single-snapshot report (freefloat evaluate --report): no training curve");
  const std::string title = options.title.empty()
                                ? default_title(scenario, snapshot, "Evaluation report")
                                : options.title;
  return write_files(std::move(f), title, out_html, std::move(messages), summary);
}

}  // namespace freefloat::report
