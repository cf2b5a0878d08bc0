// `freefloat report RUN_DIR`: the HTML + JSON run report (docs/reports.md).
#include "commands.hpp"

#include "freefloat/report/report.hpp"

#include <iostream>
#include <memory>
#include <string>

namespace freefloat::app {

namespace {

struct ReportArgs {
  std::string run_dir;
  std::string out;
  report::ReportOptions options;
};

void run_report(const ReportArgs& args) {
  const auto files = report::write_run_report(args.run_dir, args.out, args.options);
  for (const auto& m : files.messages) std::cerr << "report: note: " << m << "\n";
  std::cout << "report: " << files.html << "\nfigures: " << files.json << "\n";
}

}  // namespace

void register_report_commands(CLI::App& app) {
  auto rargs = std::make_shared<ReportArgs>();
  CLI::App* rep = app.add_subcommand(
      "report",
      "Write a self-contained HTML report of a run (+ its figures as JSON): training curve, "
      "pose errors, torques, base disturbance, success by region, 3-D replay (docs/reports.md)");
  rep->add_option("RUN_DIR", rargs->run_dir, "Run directory (docs/operations.md layout)")
      ->required()
      ->check(CLI::ExistingDirectory);
  rep->add_option("--out", rargs->out, "HTML file to write (default RUN_DIR/report.html)");
  rep->add_option("--trace-episode", rargs->options.trace_episode,
                  "Suite episode shown in the time plots and the 3-D replay")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  rep->add_option("--episodes", rargs->options.eval_episodes,
                  "Evaluation suite size (default: the run's evaluation.episodes)")
      ->check(CLI::Range(1, 100000));
  rep->add_option("--window", rargs->options.moving_average,
                  "Episodes in the training curve's moving average")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  rep->add_option("--title", rargs->options.title, "Report title");
  rep->callback([rargs] { run_report(*rargs); });
}

}  // namespace freefloat::app
