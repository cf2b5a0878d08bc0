// Reproduction of the dissertation's results (spec §6 "Results to reproduce
// or beat"; docs/results.md): one training config per case of Table 5.5
// (§5.3 cases 1-4), §5.4 cases 1-3, §6.2.1, §6.2.2 and the nine cells of
// Table 6.7, each trained in turn on the local cluster under a time budget,
// evaluated, and set beside the dissertation's figures in one table.
//
//   ReproduceOptions o;  o.cases = {"s5.3.1-reach"};  o.budget_minutes = 5;
//   auto outcomes = run_reproduction(o);   // RUN_ROOT/<case>/ + RUN_ROOT/results.{md,json}
//
// The configs are configs/reproduce/<case>.yaml (compiled into the binary;
// ReproduceOptions::configs_dir reads them from a directory instead).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

namespace freefloat::reproduce {

// The dissertation's figures for a case; < 0 where it gives none.
struct Reference {
  double success = -1.0;        // % ("success rate-capture")
  double capture_avoid = -1.0;  // % ("capture + avoid obstacle")
  double min_d = -1.0;          // m, smallest position error reported
  double min_theta_deg = -1.0;  // degrees
  double episodes = -1.0;       // training episodes (Table 5.5: until it starts to approach)
  double cpu_seconds = -1.0;    // training CPU time
  std::string source;           // where in the dissertation, e.g. "Table 5.5 case 1"
};

struct CaseInfo {
  std::string name;     // = config stem, e.g. "s6.3.2-random-joints-obstacle-noisy"
  std::string section;  // dissertation section, e.g. "§6.3.2"
  std::string title;    // one line
  Reference reference;
  // The built-in overlay (configs/reproduce/overlays/<method>.yaml) with which
  // this case learns best as measured (docs/results.md); laid over the case
  // config unless ReproduceOptions::overlay says otherwise. Empty for a case
  // given as a file.
  std::string method;
  // A case given as a training config file (its path; name = the file's
  // stem, no reference figures); empty for the built-in cases.
  std::string config_file;
};

// Every case, in table order. Names are the --cases vocabulary; "all",
// "table5.5", "s5.4", "s6.2" and "table6.7" select groups.
std::vector<CaseInfo> reproduction_cases();
// Expands a list of names and group names (unknown names throw
// std::invalid_argument listing the allowed ones); keeps table order, no
// duplicates. A name ending in ".yaml" is a training config file of its own
// (it must exist), appended after the built-in cases.
std::vector<CaseInfo> select_cases(const std::vector<std::string>& names);

// ReproduceOptions::overlay for the case configs as they are.
inline constexpr const char* kNoOverlay = "none";

struct ReproduceOptions {
  std::vector<std::string> cases;  // names or groups (select_cases)
  double budget_minutes = 5.0;     // wall-clock budget per case (> 0)
  std::string run_root = "runs/reproduce";
  std::string binary;       // the freefloat binary; default /proc/self/exe
  std::string configs_dir;  // empty: the embedded configs/reproduce
  int eval_episodes = 100;  // final evaluation suite size (seed: the config's)
  // The suite the run's best snapshot (snapshots/best) is scored on: as many
  // episodes, this seed, which must differ from every case's
  // evaluation.seed (the best was picked on that suite, so scoring it there
  // again would count its luck).
  std::uint64_t best_eval_seed = 424242;
  int actors = 0;                       // train --actors; 0: train's default
  std::vector<std::string> train_args;  // extra `freefloat train` arguments
  // Laid over every case config (common::merge_yaml) before training: a
  // built-in name (configs/reproduce/overlays/<name>.yaml, e.g. "baseline")
  // or a file path (contains '/' or ends in .yaml). Empty: each case's own
  // method (CaseInfo::method); kNoOverlay: the case configs as they are (the
  // spec's settings). The table names each row's overlay.
  std::string overlay;
  std::ostream* log = nullptr;  // progress lines (default std::cerr)
};

struct CaseOutcome {
  CaseInfo info;
  std::string run_dir;
  std::string config_path;
  std::string overlay;  // the overlay's source laid over the case config ("" for none)
  bool ok = false;
  std::string error;  // why not ok (train exit status, missing snapshot, ...)
  int eval_episodes = 0;
  double success = 0.0;        // %
  double capture_avoid = 0.0;  // %
  double min_d = 0.0;          // m, smallest over the suite's episodes
  double min_theta_deg = 0.0;  // degrees, smallest over the suite's episodes
  double min_d_mean = 0.0;     // m, mean over episodes of each episode's min d
  double min_theta_deg_mean = 0.0;
  long long env_steps = 0;
  double episodes = 0.0;                 // env_steps / episode length
  double first_success_episodes = -1.0;  // episodes at the first evaluation with success > 0
  // The run's best-ranked evaluation during training (RUN_DIR/best.json, the
  // run's own suite): success % and its episodes count; < 0 if none.
  double best_training_success = -1.0;
  int best_training_episodes = 0;
  // snapshots/best scored on the fresh suite (best_eval_seed); < 0 if none.
  double best_success = -1.0;        // %
  double best_capture_avoid = -1.0;  // %
  double best_final_d_mean = -1.0;   // m
  std::uint64_t best_version = 0;
  // The final snapshot scored on the same fresh suite as the best one, so
  // the two compare directly (success above uses the run's own seed).
  double final_fresh_success = -1.0;       // %
  double final_fresh_final_d_mean = -1.0;  // m
  long long updates = 0;                   // learner updates behind the final snapshot
  double wall_seconds = 0.0;
  std::string report;  // RUN_DIR/report.html
};

// Runs the selected cases one after another: writes RUN_ROOT/<case>.yaml
// (the config), runs `freefloat train --config ... --run-dir RUN_ROOT/<case>
// --max-minutes M` (output in RUN_ROOT/<case>.train.log), evaluates the final
// snapshot on eval_episodes episodes, writes RUN_DIR/report.html, and after
// each case rewrites RUN_ROOT/results.md and RUN_ROOT/results.json (so a
// stopped run keeps the finished rows). A failed case is a row with its
// error, not an exception; bad options throw std::invalid_argument.
std::vector<CaseOutcome> run_reproduction(const ReproduceOptions& options);

// The overlay the case trains with under ReproduceOptions::overlay `choice`
// ("" -> its method, kNoOverlay -> none): a built-in name, a file, or "".
std::string overlay_for(const CaseInfo& info, const std::string& choice);

// The overlay's (source, YAML text) for ReproduceOptions::overlay; throws
// std::invalid_argument naming the built-in overlays when the name is unknown
// and std::runtime_error when a file cannot be read.
std::pair<std::string, std::string> resolve_overlay(const std::string& name_or_path);
// The built-in overlay names.
std::vector<std::string> overlay_names();

// How a table was made, for its header.
struct TableContext {
  double budget_minutes = 0.0;
  // "" each case's own method, kNoOverlay none, else the source of the one
  // overlay of every row (each row names its own in CaseOutcome::overlay).
  std::string overlay;
  std::uint64_t best_eval_seed = 424242;  // ReproduceOptions::best_eval_seed
};

// The comparison table: markdown and JSON.
std::string results_markdown(const std::vector<CaseOutcome>& outcomes, const TableContext& context);
std::string results_json(const std::vector<CaseOutcome>& outcomes, const TableContext& context);

}  // namespace freefloat::reproduce
