// Self-contained HTML reports of a policy and its training run, with the same
// figures as JSON beside them (docs/reports.md).
//
//   // `freefloat report RUN_DIR`: the whole run, newest snapshot evaluated again
//   ReportFiles f = write_run_report("runs/r1");          // runs/r1/report.html + .json
//
//   // The evaluator service, after scoring snapshot N (eval = what it computed):
//   write_snapshot_report("runs/r1", snapshot, eval);      // runs/r1/reports/policy-N.html
//
//   // `freefloat evaluate --policy P --report out.html`: one snapshot, no run
//   write_evaluation_report(snapshot, scenario, suite, summary, "out.html");
//
// A report holds: the training curve (return per episode + moving average,
// Fig. 5.16; success rate over training), d(t) and ϑ(t) with the d0/ϑ0 bands
// (Fig. 5.18), joint torques (Fig. 5.19), Σφ̇² (Fig. 5.23), base position and
// attitude disturbance (Fig. 5.27), success by region of the target range,
// and a scrubbable 3-D replay of one evaluation episode. The HTML inlines
// Chart.js, three.js and the data: it opens from disk with no network.
// Missing or malformed run files (episodes.jsonl, metrics.jsonl, eval/) do
// not fail the report: each problem is listed in it (and in
// ReportFiles::messages) with the file and line.
#pragma once

#include "freefloat/envs/scenario.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace freefloat::report {

struct ReportOptions {
  int trace_episode = 0;     // suite episode recorded for the time plots and the 3-D replay
  int moving_average = 100;  // episodes in the training curve's moving average (>= 1)
  int eval_episodes = 0;     // write_run_report: suite size; 0 = the run's evaluation.episodes
  std::string title;         // default: scenario and snapshot version
};

struct ReportFiles {
  std::string html;                   // the report
  std::string json;                   // the same figures as JSON (html path with .json)
  std::vector<std::string> messages;  // problems found in the inputs, as shown in the report
  evaluator::EvalSummary evaluation;  // the evaluation the report shows
};

// Reads RUN_DIR (docs/operations.md layout: config.yaml, snapshots/latest,
// eval/policy-<N>.json, metrics.jsonl, episodes.jsonl), evaluates the newest
// snapshot on the run's suite with a trace, and writes out_html (default
// RUN_DIR/report.html) and its .json. Throws std::runtime_error naming the
// path when RUN_DIR has no config.yaml or no readable snapshot.
ReportFiles write_run_report(const std::string& run_dir, const std::string& out_html = "",
                             const ReportOptions& options = {});

// For every evaluated snapshot of a run: writes RUN_DIR/reports/policy-<N>.html
// (+ .json), N = snapshot.metadata.policy_version, from the evaluation the
// caller already has (`eval`, on the run's suite from config.yaml); runs only
// the one traced episode. Reads the run's training files as write_run_report.
ReportFiles write_snapshot_report(const std::string& run_dir,
                                  const policy::PolicySnapshot& snapshot,
                                  const evaluator::EvalSummary& eval,
                                  const ReportOptions& options = {});

// A single snapshot without a run directory (no training curve): `summary`
// is its evaluation on `suite`; the traced episode is suite episode
// options.trace_episode.
ReportFiles write_evaluation_report(const policy::PolicySnapshot& snapshot,
                                    const envs::ScenarioConfig& scenario,
                                    const evaluator::SuiteOptions& suite,
                                    const evaluator::EvalSummary& summary,
                                    const std::string& out_html, const ReportOptions& options = {});

}  // namespace freefloat::report
