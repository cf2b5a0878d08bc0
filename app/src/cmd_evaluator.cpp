// `freefloat evaluate`: scores a policy snapshot on a seeded suite (spec §6).
#include "commands.hpp"

#include "freefloat/envs/scenario.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/report/report.hpp"
#include "freefloat/training/train_config.hpp"

#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace freefloat::app {

namespace {

struct EvaluateArgs {
  std::string policy_path;
  std::string scenario;  // empty: the snapshot's own scenario
  std::string config;    // a training config (e.g. RUN_DIR/config.yaml): its scenario + overrides
  std::vector<std::string> overrides;
  int episodes = 100;
  std::uint64_t seed = 0;
  bool json = false;
  bool per_episode = false;
  std::string report_path;  // empty: no report
  int trace_episode = 0;
};

void run_evaluate(const EvaluateArgs& args) {
  const policy::PolicySnapshot snapshot = policy::load_snapshot(args.policy_path);
  envs::ScenarioConfig scenario;
  if (!args.config.empty()) {
    // The run's own episodes: its scenario_overrides (reward weights such as
    // p_j, target ranges) are what its evaluator scored the policy on.
    scenario = training::load_train_config(args.config).scenario;
  } else {
    const std::string scenario_name =
        args.scenario.empty() ? snapshot.metadata.scenario_name : args.scenario;
    if (scenario_name.empty()) {
      throw std::invalid_argument("the snapshot '" + args.policy_path +
                                  "' names no scenario: pass --scenario NAME or --config FILE");
    }
    scenario = envs::load_scenario(scenario_name);
  }
  // The learning features the policy was trained with (docs/observation.md)
  // are part of what it reads, whatever scenario it is scored on.
  scenario.observation = envs::observation_options_of(snapshot.metadata.observation_names);
  if (!args.overrides.empty()) {
    envs::apply_scenario_overrides(scenario, envs::overrides_from_assignments(args.overrides),
                                   "--set");
  }
  const policy::Policy policy(snapshot);
  evaluator::SuiteOptions suite;
  suite.episodes = args.episodes;
  suite.seed = args.seed;
  const bool interactive = !args.json;
  const auto summary = evaluator::evaluate(policy, scenario, suite, [&](int done, int total) {
    if (interactive && (done % 10 == 0 || done == total)) {
      std::cerr << "\revaluating " << scenario.name << ": " << done << "/" << total << " episodes"
                << std::flush;
      if (done == total) std::cerr << "\n";
    }
  });
  if (args.json) {
    std::cout << evaluator::to_json(summary, args.per_episode) << "\n";
  } else {
    std::cout << evaluator::to_text(summary);
  }
  if (!args.report_path.empty()) {
    report::ReportOptions options;
    options.trace_episode = args.trace_episode;
    const auto files = report::write_evaluation_report(snapshot, scenario, suite, summary,
                                                       args.report_path, options);
    std::cerr << "report: " << files.html << " (figures: " << files.json << ")\n";
  }
}

}  // namespace

void register_evaluator_commands(CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "Score a policy snapshot on a seeded evaluation suite (spec §6), no exploration");
  cmd->add_option("--policy", args->policy_path, "Policy snapshot file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--scenario", args->scenario,
                  "Scenario name (spec §5) or file; default: the one the snapshot was trained on");
  cmd->add_option("--config", args->config,
                  "Training config (e.g. RUN_DIR/config.yaml): score on its scenario with its "
                  "scenario_overrides, as the run's own evaluator does")
      ->check(CLI::ExistingFile)
      ->excludes("--scenario");
  cmd->add_option("--set", args->overrides,
                  "Scenario override KEY=VALUE, e.g. noise.kind=gaussian (repeatable)");
  cmd->add_option("--episodes", args->episodes, "Episodes in the suite")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Suite seed (episode i uses derive_seed(seed, i))")
      ->capture_default_str();
  cmd->add_flag("--json", args->json,
                "Print one JSON object: episodes, success_rate, capture_avoid_rate, min_d_mean, "
                "min_theta_deg_mean, ...");
  cmd->add_flag("--per-episode", args->per_episode, "With --json: include every episode's result");
  cmd->add_option("--report", args->report_path,
                  "Also write a self-contained HTML report here (+ the figures as .json beside it; "
                  "docs/reports.md)");
  cmd->add_option("--trace-episode", args->trace_episode,
                  "Suite episode shown in the report's time plots and 3-D replay")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->callback([args] { run_evaluate(*args); });
}

}  // namespace freefloat::app
