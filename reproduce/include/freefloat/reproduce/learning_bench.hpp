// The learning benchmark (`freefloat bench learning`): one case trained under
// a fixed budget with K seeds, each run's final and best snapshots scored on
// one fresh seeded suite, as JSON lines. The yardstick every learning change
// is judged on (docs/learning.md, "The learning benchmark").
//
//   LearningBenchOptions o;  o.case_name = "s5.3.1-reach";  o.minutes = 10;  o.seeds = 3;
//   run_learning_bench(o, std::cout);   // one line per seed, then a summary line
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace freefloat::reproduce {

struct LearningBenchOptions {
  std::string case_name;        // a reproduction case name or a training config file (.yaml)
  double minutes = 10.0;        // wall-clock training budget per seed (> 0)
  long long max_env_steps = 0;  // also stop at this many env steps (0: no step budget)
  int seeds = 1;                // runs, with seeds first_seed .. first_seed + seeds - 1
  std::uint64_t first_seed = 1;
  std::string overlay;                // as ReproduceOptions::overlay ("": the case's method)
  int actors = 0;                     // train --actors; 0: train's default
  bool single_process = false;        // train --single-process
  int eval_episodes = 100;            // fresh suite size
  std::uint64_t suite_seed = 424242;  // the fresh suite's seed
  std::string run_root = "runs/bench-learning";
  std::string binary;           // the freefloat binary; default /proc/self/exe
  std::ostream* log = nullptr;  // progress lines (default std::cerr)
};

// Summary over the seeds; every field is also in the summary JSON line.
struct LearningBenchSummary {
  int runs = 0;    // seeds that trained and were scored
  int failed = 0;  // seeds whose training or scoring failed (their lines say why)
  double best_success_mean = 0.0, best_success_min = 0.0, best_success_max = 0.0;
  double final_success_mean = 0.0, final_success_min = 0.0, final_success_max = 0.0;
};

// Trains and scores each seed in turn (RUN_ROOT/seed-S/), writing one JSON
// object per line to `out`: {"bench":"learning", "case", "seed",
// "best_success_pct", "final_success_pct", "best_final_d_mean_m",
// "final_final_d_mean_m", "env_steps", "updates", "wall_seconds", ...} per
// seed, then {"bench":"learning", "summary": true, ...} with the mean, min and
// max over the seeds. Bad options throw std::invalid_argument.
LearningBenchSummary run_learning_bench(const LearningBenchOptions& options, std::ostream& out);

}  // namespace freefloat::reproduce
