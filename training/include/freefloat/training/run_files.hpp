// The run directory's files (docs/configuration.md, "Run directory"), shared
// by the single-process trainer and the cluster services so both leave the
// same layout:
//   config.yaml, metrics.jsonl, snapshots/policy-<N>.pb, snapshots/latest,
//   snapshots/best, eval/policy-<N>.json, best.json, summary.json
//
//   prepare_run_dir(config, "runs/r1");                      // dirs + config.yaml
//   auto snap = build_snapshot(ddpg, env.model(), env.observation_layout(),
//                              config, {.version = 3, .env_steps = n, .run_id = "r1"});
//   std::string path = write_snapshot("runs/r1", snap);      // + snapshots/latest
//   auto eval = evaluate_snapshot(snap, config);             // the run's fixed suite
//   write_evaluation("runs/r1", 3, eval);                    // eval/policy-3.json
//   update_best_snapshot("runs/r1", snap, eval);             // snapshots/best if it ranks first
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/train_config.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

namespace freefloat::training {

// Creates RUN_DIR, RUN_DIR/snapshots and RUN_DIR/eval, and writes
// RUN_DIR/config.yaml (the resolved config) atomically. Throws
// std::runtime_error naming the directory if it cannot be created.
void prepare_run_dir(const TrainConfig& config, const std::string& run_dir);

// The replay buffer options a training config's learner block asks for.
learner::ReplayOptions replay_options(const learner::LearnerOptions& options);

// The run id recorded in snapshots and message headers: the run directory's
// last path component ("runs/r1/" -> "r1").
std::string run_id_of(const std::string& run_dir);

// Highest N of DIR/policy-N<extension> (".pb" in snapshots/, ".json" in
// eval/); 0 if there is none or DIR does not exist.
std::uint64_t highest_policy_version(const std::filesystem::path& dir,
                                     const std::string& extension);

// The observation elements learner.joint_rate_feedback reads: dq1..dqN of
// `layout`, one per gain (empty when the feedback is off), for the Ddpg
// constructor. Throws std::invalid_argument when the layout lacks a rate.
std::vector<int> rate_feedback_indices(const learner::LearnerOptions& options,
                                       const envs::ObservationLayout& layout);

struct SnapshotInfo {
  std::uint64_t version = 0;    // policy version (monotonic within the run)
  std::uint64_t env_steps = 0;  // env steps collected when it was taken
  std::string run_id;
};

// The learner's current actor + normaliser (+ rate feedback) as a snapshot with full metadata
// (model, scenario, observation/action names, counters, config hash).
policy::PolicySnapshot build_snapshot(const learner::Ddpg& ddpg,
                                      const envs::ModelDescription& model,
                                      const envs::ObservationLayout& layout,
                                      const TrainConfig& config, const SnapshotInfo& info);

// Writes RUN_DIR/snapshots/policy-<version>.pb and then snapshots/latest (a
// copy), both atomically; returns the policy-<version>.pb path.
std::string write_snapshot(const std::string& run_dir, const policy::PolicySnapshot& snapshot);

// Scores a snapshot on the run's fixed evaluation suite (config.evaluation:
// episodes, seed; scenario config.scenario; no exploration noise).
evaluator::EvalSummary evaluate_snapshot(const policy::PolicySnapshot& snapshot,
                                         const TrainConfig& config);

// Writes RUN_DIR/eval/policy-<version>.json (with per-episode results) atomically.
void write_evaluation(const std::string& run_dir, std::uint64_t version,
                      const evaluator::EvalSummary& eval);

// Whether evaluation `a` ranks above `b` on the same suite: the higher success
// rate, then the higher capture + avoid rate, then the lower mean final d.
// Equal ranks are not "better" (the earlier snapshot keeps its place).
bool ranks_above(const evaluator::EvalSummary& a, const evaluator::EvalSummary& b);

struct BestUpdate {
  bool is_best = false;            // `snapshot` is now snapshots/best
  std::uint64_t best_version = 0;  // the best snapshot's version after the call
  // Non-empty when best.json existed but could not be read (torn,
  // edited, an older layout): it was replaced, and this says why.
  std::string replaced_invalid;
};

// RUN_DIR/best.json: which snapshot is snapshots/best, and its figures.
struct BestRecord {
  std::uint64_t policy_version = 0;
  std::uint64_t env_steps = 0;
  evaluator::EvalSummary eval;  // episodes and the ranking figures only
};
// nullopt when the run has no best yet; throws std::runtime_error naming the
// file when it exists but cannot be read.
std::optional<BestRecord> read_best_record(const std::string& run_dir);

// One line for progress output: "RUN_DIR/snapshots/best (version N at S env
// steps: success X % of E episodes)", or why there is none.
std::string describe_best(const std::string& run_dir);

// Keeps RUN_DIR/snapshots/best, the snapshot whose evaluation on the run's
// fixed suite ranks first so far (ranks_above), and RUN_DIR/best.json
// naming it (policy_version, env_steps and the ranking figures). DDPG/TD3
// policies do not improve monotonically, so the newest snapshot is often not
// the one to deploy (docs/operations.md). Both files are written atomically,
// the snapshot first; the state lives in the files, so an evaluator restarted
// on a resumed run goes on from the same best.
BestUpdate update_best_snapshot(const std::string& run_dir, const policy::PolicySnapshot& snapshot,
                                const evaluator::EvalSummary& eval);

// The metrics.jsonl line for an evaluation: {"event":"evaluation",
// "policy_version", "env_steps", "updates", "wall_s", "eval": {...}} (no newline).
std::string evaluation_jsonl(std::uint64_t version, std::int64_t env_steps, std::int64_t updates,
                             double wall_seconds, const evaluator::EvalSummary& eval);
// The env steps of the first evaluation in RUN_DIR/metrics.jsonl with a
// success rate above 0; nullopt if none (or no metrics.jsonl). Lines that are
// not JSON objects are skipped (a run killed mid-write leaves a torn last line).
std::optional<std::int64_t> first_successful_evaluation(const std::string& run_dir);

// One finished training episode, as a line of RUN_DIR/episodes.jsonl:
//   {"env_steps":N,"actor":I,"return":R,"length":L,"success":true,
//    "capture_avoid":false,"wall_seconds":S,"min_d":D,"min_theta_deg":T,
//    "diverged":false}
// env_steps is the learner's (or trainer's) total env steps when the episode
// arrived; wall_seconds the learner's wall time then (summed over resumes);
// actor is the actor id (0 in the single-process trainer). The report
// reads these keys for the training curve: keep them. diverged
// (added last): the physics ran away and the env cut the episode short.
struct EpisodeRecord {
  std::int64_t env_steps = 0;
  std::uint32_t actor = 0;
  double episode_return = 0.0;
  int length = 0;
  bool success = false;
  bool capture_avoid = false;
  double wall_seconds = 0.0;
  double min_d = 0.0;          // m
  double min_theta_deg = 0.0;  // degrees
  bool diverged = false;       // ended by a physics divergence (truncated)
};

// Appends EpisodeRecords to RUN_DIR/episodes.jsonl (created if missing; a
// resumed run appends). Formats into a fixed buffer: no allocation per line.
// flush() after each batch so readers see whole lines.
class EpisodeLog {
 public:
  // Throws std::runtime_error naming the file if it cannot be opened.
  explicit EpisodeLog(const std::string& run_dir);
  void append(const EpisodeRecord& record);
  // Writes the appended records out; false when that failed (a full disk):
  // they are lost and counted, nothing throws, the next flush tries again.
  bool flush();
  std::uint64_t records_lost() const { return records_lost_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ofstream out_;
  std::uint64_t pending_ = 0;  // appended since the last flush
  std::uint64_t records_lost_ = 0;
};

}  // namespace freefloat::training
