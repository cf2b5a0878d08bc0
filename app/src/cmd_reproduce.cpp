// `freefloat reproduce` (the dissertation's tables, docs/results.md) and
// `freefloat bench learning` (docs/learning.md, "The learning benchmark").
#include "commands.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/reproduce/learning_bench.hpp"
#include "freefloat/reproduce/reproduce.hpp"

#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::app {

namespace {

struct ReproduceArgs {
  std::vector<std::string> cases;
  double budget_minutes = 5.0;
  std::string run_root = "runs/reproduce";
  std::string configs_dir;
  int eval_episodes = 100;
  int actors = 0;
  std::string overlay;
  long long max_env_steps = 0;
  std::uint64_t best_eval_seed = 424242;
  bool list = false;
};

void run_reproduce(const ReproduceArgs& args) {
  if (args.list) {
    for (const auto& c : reproduce::reproduction_cases()) {
      std::cout << c.name << "  " << c.section << "  " << c.title << "  [" << c.reference.source
                << "]  method " << c.method << "\n";
    }
    for (const auto& n : reproduce::overlay_names())
      std::cout << "overlay " << n << "  configs/reproduce/overlays/" << n << ".yaml\n";
    return;
  }
  if (args.cases.empty()) {
    throw std::invalid_argument(
        "reproduce needs --cases LIST (names or groups: all, table5.5, s5.4, s6.2, table6.7; "
        "--list shows the names)");
  }
  reproduce::ReproduceOptions o;
  o.cases = args.cases;
  o.budget_minutes = args.budget_minutes;
  o.run_root = args.run_root;
  o.configs_dir = args.configs_dir;
  o.eval_episodes = args.eval_episodes;
  o.actors = args.actors;
  o.overlay = args.overlay;
  o.best_eval_seed = args.best_eval_seed;
  if (args.max_env_steps > 0)
    o.train_args = {"--max-env-steps", std::to_string(args.max_env_steps)};
  const auto outcomes = reproduce::run_reproduction(o);
  std::cout << common::read_file(args.run_root + "/results.md");
  std::cout << "\nresults: " << args.run_root << "/results.md, " << args.run_root
            << "/results.json\n";
  int failed = 0;
  for (const auto& c : outcomes) failed += c.ok ? 0 : 1;
  if (failed > 0) {
    throw std::runtime_error(std::to_string(failed) + " of " + std::to_string(outcomes.size()) +
                             " reproduction cases failed (see the table and their train logs)");
  }
}

}  // namespace

void register_reproduce_commands(CLI::App& app, CLI::App& bench) {
  auto pargs = std::make_shared<ReproduceArgs>();
  CLI::App* rp = app.add_subcommand(
      "reproduce",
      "Train the dissertation's cases one after another on the local cluster and compare with "
      "its tables (spec §6; docs/results.md)");
  rp->add_option("--cases", pargs->cases,
                 "Comma-separated case names or groups (all, table5.5, s5.4, s6.2, table6.7)")
      ->delimiter(',');
  rp->add_option("--budget-minutes", pargs->budget_minutes, "Wall-clock training time per case")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  rp->add_option("--run-root", pargs->run_root, "Where the runs and results.{md,json} go")
      ->capture_default_str();
  rp->add_option("--configs", pargs->configs_dir,
                 "Read <case>.yaml from this directory instead of the built-in configs/reproduce");
  rp->add_option("--eval-episodes", pargs->eval_episodes, "Final evaluation suite size")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  rp->add_option("--actors", pargs->actors, "Actor processes per training run (default train's)")
      ->check(CLI::Range(1, 64));
  rp->add_option("--overlay", pargs->overlay,
                 "YAML laid over every case config: a built-in name (learning-aids, "
                 "decision-interval, decision-interval-wide, baseline; --list), a file, or "
                 "none (the configs as they are); default: each case's own method (--list; "
                 "docs/results.md)");
  rp->add_option("--max-env-steps", pargs->max_env_steps,
                 "Also stop each case at this many env steps (whichever budget ends first)")
      ->check(CLI::PositiveNumber);
  rp->add_option("--best-eval-seed", pargs->best_eval_seed,
                 "Suite seed the run's best snapshot is scored on (not any case's evaluation seed)")
      ->capture_default_str();
  rp->add_flag("--list", pargs->list, "List the cases and the built-in overlays and exit");
  rp->callback([pargs] { run_reproduce(*pargs); });

  auto largs = std::make_shared<reproduce::LearningBenchOptions>();
  CLI::App* lb = bench.add_subcommand(
      "learning",
      "Train one case under a fixed budget with K seeds and score each run's final and best "
      "snapshots on one fresh seeded suite (JSON lines; docs/learning.md)");
  lb->add_option("--case", largs->case_name,
                 "A reproduction case (freefloat reproduce --list) or a training config .yaml")
      ->required();
  lb->add_option("--minutes", largs->minutes, "Wall-clock training budget per seed")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  lb->add_option("--max-env-steps", largs->max_env_steps,
                 "Also stop at this many env steps (whichever budget ends first; 0: none)")
      ->check(CLI::NonNegativeNumber);
  lb->add_option("--seeds", largs->seeds, "Runs, with seeds --first-seed, --first-seed + 1, ...")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  lb->add_option("--first-seed", largs->first_seed, "Seed of the first run")->capture_default_str();
  lb->add_option("--overlay", largs->overlay,
                 "YAML laid over the case config: a built-in name (learning-aids, "
                 "decision-interval, decision-interval-wide, baseline), a file, or none; "
                 "default: the case's own method (freefloat reproduce --list)");
  lb->add_option("--actors", largs->actors, "Actor processes (default train's)")
      ->check(CLI::Range(1, 64));
  lb->add_flag("--single-process", largs->single_process,
               "Train in one process (train --single-process)");
  lb->add_option("--episodes", largs->eval_episodes, "Episodes of the fresh suite")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  lb->add_option("--suite-seed", largs->suite_seed,
                 "Seed of the fresh suite (not the case's own evaluation seed)")
      ->capture_default_str();
  lb->add_option("--run-root", largs->run_root, "Where the runs go (RUN_ROOT/seed-S/)")
      ->capture_default_str();
  lb->callback([largs] {
    const auto s = reproduce::run_learning_bench(*largs, std::cout);
    if (s.failed > 0) {
      throw std::runtime_error(std::to_string(s.failed) + " of " + std::to_string(largs->seeds) +
                               " runs failed (their JSON lines say why)");
    }
  });
}

}  // namespace freefloat::app
