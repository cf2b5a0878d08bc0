// `freefloat train`: a local training run on this machine.
#include "commands.hpp"

#include "freefloat/report/report.hpp"
#include "freefloat/services/local_cluster.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include <filesystem>
#include <optional>
#include <stdexcept>

#include <unistd.h>
#include <atomic>
#include <chrono>

#include <csignal>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::app {

namespace {

// The one piece of process-wide state: POSIX signal handlers cannot reach
// anything else. It only asks the trainer to stop at its next step.
std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

extern "C" void handle_stop_signal(int) { stop_flag().store(true); }

struct TrainArgs {
  std::string config_path;
  std::string scenario;
  std::vector<std::string> overrides;
  std::string run_dir;
  std::int64_t max_env_steps = -1;
  double max_minutes = -1.0;
  std::int64_t seed = -1;
  int actors = 0;
  int envs = 0;
  bool single_process = false;
  bool no_report = false;
  std::string resume;  // RUN_DIR to continue
};

std::string default_run_dir(const std::string& scenario) {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::ostringstream name;
  name << "runs/" << scenario << "-" << std::put_time(&tm, "%Y%m%d-%H%M%S");
  return name.str();
}

// The end-of-run report (docs/reports.md). A report that cannot be written
// (e.g. no snapshot after an immediate Ctrl-C) is said, not fatal: the run's
// results are already on disk.
void write_final_report(const std::string& run_dir) {
  try {
    std::cerr << "[train] writing the run report (one more pass over the evaluation suite)\n";
    const report::ReportFiles files = report::write_run_report(run_dir);
    std::cout << "report:          " << files.html << "\n";
    for (const auto& m : files.messages) std::cout << "report note:     " << m << "\n";
  } catch (const std::exception& e) {
    std::cout << "report:          not written (" << e.what() << "); retry with `freefloat report "
              << run_dir << "`\n";
  }
}

void print_cluster_summary(const std::string& run_dir, const services::LocalClusterSummary& s) {
  std::cout << "run directory:   " << run_dir << "\n"
            << "env steps:       " << s.env_steps << "\n"
            << "updates:         " << s.updates << "\n"
            << "episodes:        " << s.episodes << "\n"
            << "diverged:        " << s.episodes_diverged
            << " episodes (physics ran away; cut short)\n"
            << "counts from:     "
            << (s.from_learner_summary ? run_dir + "/summary.json"
                                       : std::string("the last status poll (no summary.json)"))
            << "\n"
            << "final policy:    " << run_dir << "/snapshots/latest (version " << s.weights_version
            << ")\n"
            << "best policy:     " << training::describe_best(run_dir) << "\n"
            << "evaluations:     " << s.evaluations << " in " << run_dir << "/eval\n";
}

void print_single_process_summary(const training::RunSummary& summary) {
  const auto& e = summary.final_evaluation;
  std::cout << "run directory:   " << summary.run_dir << "\n"
            << "env steps:       " << summary.env_steps << "\n"
            << "updates:         " << summary.updates << "\n"
            << "final policy:    " << summary.final_snapshot << " (version "
            << summary.final_policy_version << ")\n"
            << std::fixed << std::setprecision(1) << "final evaluation: success "
            << 100.0 * e.success_rate << " %, capture+avoid " << 100.0 * e.capture_avoid_rate
            << " % over " << e.episodes << " episodes of " << e.scenario << "\n";
}

// `train --resume RUN_DIR`: the local cluster (or, with
// --single-process, the single-process trainer) continues the run from its
// newest checkpoint with the run's own config; new budgets count the whole
// run (resumed totals included) and do not change RUN_DIR/config.yaml.
void run_resume(const TrainArgs& args) {
  namespace fs = std::filesystem;
  const std::string& run_dir = args.resume;
  if (!args.run_dir.empty() && fs::path(args.run_dir) != fs::path(run_dir)) {
    throw std::invalid_argument("--run-dir " + args.run_dir + " and --resume " + run_dir +
                                " name different runs; --resume RUN_DIR alone continues RUN_DIR");
  }
  if (!args.overrides.empty()) {
    throw std::invalid_argument("--set cannot change a resumed run's scenario (" + run_dir +
                                "/config.yaml is the run's config); leave --set out");
  }
  const std::string own = (fs::path(run_dir) / "config.yaml").string();
  if (!fs::exists(own)) {
    throw std::invalid_argument("--resume " + run_dir +
                                ": no config.yaml there (is it a run directory of `train`?)");
  }
  const training::TrainConfig config = training::load_train_config(own);
  // What the command line asks for, compared with the run's config: the same
  // flags on the same base give the same config, anything else is named.
  training::TrainConfig asked =
      args.config_path.empty() ? config : training::load_train_config(args.config_path);
  if (!args.scenario.empty()) asked.scenario_name = args.scenario;
  if (args.seed >= 0) asked.seed = static_cast<std::uint64_t>(args.seed);
  if (args.envs > 0) asked.collector.envs = args.envs;
  training::resolve_scenario(asked);
  const std::vector<std::string> diff = training::config_differences(config, asked);
  if (!diff.empty()) {
    std::string what;
    for (const auto& d : diff) what += "\n  " + d;
    throw std::invalid_argument(
        "--resume " + run_dir + ": " +
        (args.config_path.empty() ? std::string("the command line")
                                  : "--config " + args.config_path) +
        " differs from the run's own " + own + ":" + what +
        "\na resumed run keeps its config; leave --config/--scenario/--seed/--envs out (budgets "
        "--max-env-steps/--max-minutes may change)");
  }
  // Budgets: the flags, else the run's config; both count the whole run.
  const std::int64_t max_env_steps =
      args.max_env_steps >= 0 ? args.max_env_steps : config.max_env_steps;
  const double max_minutes = args.max_minutes >= 0 ? args.max_minutes : config.max_minutes;
  const training::LoadedCheckpoint last = training::load_latest_checkpoint(run_dir);
  const training::CheckpointCounters& k = last.checkpoint.counters;
  if (max_env_steps > 0 && k.env_steps >= max_env_steps) {
    throw std::invalid_argument(
        "--resume " + run_dir + ": the run already has " + std::to_string(k.env_steps) +
        " env steps (" + last.path + "), at or over the budget of " +
        std::to_string(max_env_steps) +
        "; budgets count the whole run: give a larger --max-env-steps (0 = unlimited)");
  }
  if (max_minutes > 0 && k.wall_seconds >= 60.0 * max_minutes) {
    std::ostringstream m;
    m << std::fixed << std::setprecision(1) << k.wall_seconds / 60.0;
    throw std::invalid_argument("--resume " + run_dir + ": the run's learner has already run " +
                                m.str() + " minutes, at or over --max-minutes " +
                                std::to_string(max_minutes) +
                                "; budgets count the whole run: give a larger --max-minutes");
  }
  std::cerr << "[train] resuming " << run_dir << " from " << last.path << ": " << k.env_steps
            << " env steps, " << last.checkpoint.learner.updates << " updates, " << k.episodes
            << " episodes, weights version " << k.weights_version << "\n";
  std::signal(SIGINT, handle_stop_signal);
  std::signal(SIGTERM, handle_stop_signal);
  if (args.single_process) {
    training::TrainerOptions options;
    options.progress = &std::cerr;
    options.stop = &stop_flag();
    options.resume = true;
    options.max_env_steps = max_env_steps;
    options.max_minutes = max_minutes;
    print_single_process_summary(training::train_single_process(config, run_dir, options));
    if (!args.no_report) write_final_report(run_dir);
    return;
  }
  services::LocalClusterOptions cluster;
  cluster.config = config;
  cluster.run_dir = run_dir;
  cluster.resume = true;
  cluster.max_env_steps = max_env_steps;
  cluster.max_minutes = max_minutes;
  cluster.actors = args.actors > 0 ? args.actors : 2;
  cluster.envs_per_actor = args.envs;
  cluster.stop = &stop_flag();
  cluster.redraw_progress = ::isatty(STDERR_FILENO) == 1;
  print_cluster_summary(run_dir, services::run_local_cluster(cluster));
  if (!args.no_report) write_final_report(run_dir);
}

void run_train(const TrainArgs& args) {
  if (!args.resume.empty()) {
    run_resume(args);
    return;
  }
  training::TrainConfig config = args.config_path.empty()
                                     ? training::default_train_config()
                                     : training::load_train_config(args.config_path);
  if (!args.scenario.empty()) config.scenario_name = args.scenario;
  if (!args.overrides.empty()) {
    config.scenario_overrides_yaml += envs::overrides_from_assignments(args.overrides);
  }
  if (args.max_env_steps >= 0) config.max_env_steps = args.max_env_steps;
  if (args.max_minutes >= 0) config.max_minutes = args.max_minutes;
  if (args.seed >= 0) config.seed = static_cast<std::uint64_t>(args.seed);
  if (args.envs > 0) config.collector.envs = args.envs;
  training::resolve_scenario(config);
  const std::string run_dir =
      args.run_dir.empty() ? default_run_dir(config.scenario.name) : args.run_dir;
  std::signal(SIGINT, handle_stop_signal);
  std::signal(SIGTERM, handle_stop_signal);
  if (!args.single_process) {
    services::LocalClusterOptions cluster;
    cluster.config = config;
    cluster.run_dir = run_dir;
    cluster.actors = args.actors > 0 ? args.actors : 2;
    cluster.envs_per_actor = args.envs;
    cluster.stop = &stop_flag();
    cluster.redraw_progress = ::isatty(STDERR_FILENO) == 1;
    print_cluster_summary(run_dir, services::run_local_cluster(cluster));
    if (!args.no_report) write_final_report(run_dir);
    return;
  }
  training::TrainerOptions options;
  options.progress = &std::cerr;
  options.stop = &stop_flag();
  print_single_process_summary(training::train_single_process(config, run_dir, options));
  if (!args.no_report) write_final_report(run_dir);
}

}  // namespace

void register_training_commands(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand(
      "train", "Train a policy on this machine (DDPG/TD3, spec §6); Ctrl-C stops cleanly");
  cmd->add_option("--config", args->config_path, "Training config YAML (docs/configuration.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scenario", args->scenario,
                  "Scenario name (spec §5) or file; overrides the config's");
  cmd->add_option("--set", args->overrides, "Scenario override KEY=VALUE (repeatable)");
  cmd->add_option("--run-dir", args->run_dir, "Run directory (default runs/<scenario>-<UTC time>)");
  cmd->add_option("--max-env-steps", args->max_env_steps,
                  "Env-step budget (0 = unlimited); with --resume, of the whole run (resumed "
                  "steps included)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-minutes", args->max_minutes,
                  "Wall-clock budget in minutes (0 = unlimited); with --resume, learner time of "
                  "the whole run (summed over resumes)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--resume", args->resume,
                  "Continue the run in RUN_DIR from its newest checkpoint, with its own "
                  "config.yaml (a differing --config/--scenario is refused); counters, snapshot "
                  "versions and episodes.jsonl continue; budgets count the resumed totals")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--seed", args->seed, "Run seed")->check(CLI::NonNegativeNumber);
  cmd->add_option("--envs", args->envs, "Environments stepped together (cluster: per actor)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--actors", args->actors, "Actor processes of the local cluster (default 2)")
      ->check(CLI::Range(1, 1024));
  cmd->add_flag(
      "--no-report", args->no_report,
      "Skip the end-of-run HTML report (RUN_DIR/report.html; `freefloat report` makes it later)");
  cmd->add_flag("--single-process", args->single_process,
                "Env pool + learner + evaluation in this one process (debugging, tests)");
  cmd->callback([args] { run_train(*args); });
}

}  // namespace freefloat::app
