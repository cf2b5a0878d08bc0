// The learner's loop without sockets, used unchanged by `train
// --single-process` (fed by a Collector in the same process) and by the
// cluster's learner service (fed by decoded ingest batches):
//   - the replay buffer, the DDPG/TD3 learner and the rate limiter that ties
//     updates to env steps (updates_per_env_step, learning_starts), so the
//     result does not depend on who feeds it;
//   - policy versions that only grow: a new version every
//     `publish_every_updates` updates (on_publish), a snapshot file every
//     evaluation.every_env_steps env steps and at the end (on_snapshot);
//   - a checkpoint every checkpoint.every_seconds and at the end, and resume
//     from the newest one that verifies (counters, networks, optimiser,
//     normaliser, limiter, replay with checkpoint.replay);
//   - the whole-run budgets (env steps, learner minutes summed over resumes);
//   - a guard against poison: an update whose loss is not finite, or a
//     state found holding NaN/Inf (checked about once a second, before every
//     publish and every checkpoint), is undone: the networks, optimiser and
//     normaliser last found finite are restored, counted and logged, so no
//     NaN reaches a snapshot or a checkpoint and the learner goes on;
//   - the learner's metrics (freefloat_learner_* series in a registry the
//     caller may add to, written to RUN_DIR/metrics.jsonl every
//     report_seconds), RUN_DIR/episodes.jsonl and RUN_DIR/summary.json.
// Disk trouble (a full disk) never stops training: failed metric and episode
// lines are counted and the outage is logged once.
//
//   LearnerLoop loop(config, {.run_dir = "runs/r1"}, env.model(), env.observation_layout());
//   loop.on_publish = [&](const policy::PolicySnapshot& s, std::uint64_t v) { broadcast(s); };
//   loop.start();                                   // version 1 (or the resumed one + 1)
//   while (!loop.budget_reached()) {
//     if (loop.can_insert()) {
//       loop.observe(obs_columns);                  // the normaliser, when it is on
//       loop.insert(obs, action, reward, next_obs, discount);
//       loop.add_env_steps(n);
//       loop.episode_end(record, actor);
//     }
//     loop.run_updates(std::chrono::milliseconds(20));
//     loop.tick();                                  // snapshot / checkpoint / metrics when due
//   }
//   LearnerLoopSummary s = loop.finish(false);
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/learner/replay.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"

#include <Eigen/Core>

#include <chrono>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>

namespace freefloat::training {

struct LearnerLoopOptions {
  std::string run_dir;
  bool resume = false;  // continue RUN_DIR from its newest checkpoint
  // Budgets of this invocation instead of the config's (which stays the
  // run's identity). Both count the whole run, resumed totals included
  // (0 = unlimited).
  std::optional<std::int64_t> max_env_steps{};
  std::optional<double> max_minutes{};
  std::int64_t publish_every_updates = 100;  // >= 1
  std::ostream* log = nullptr;               // std::cerr when null
  std::string log_tag = "[learner]";         // prefix of every log line
  // Free space of run_dir below which one line warns (and one more says when
  // twice this is free again); the gauge freefloat_learner_run_dir_free_bytes
  // is set either way.
  double low_disk_bytes = 1024.0 * 1024.0 * 1024.0;
};

// The run's totals (whole run: resumed ones included).
struct LearnerLoopCounters {
  std::int64_t env_steps = 0;
  std::int64_t transitions = 0;
  std::int64_t episodes = 0;
  std::int64_t episodes_diverged = 0;
  std::int64_t updates = 0;
  std::uint64_t weights_version = 0;
  std::uint64_t latest_snapshot_version = 0;
  std::uint32_t resumes = 0;
  double wall_seconds = 0.0;  // learner time summed over the run's invocations
  // Updates undone for a non-finite loss or state (the state last found
  // finite restored, the update count kept).
  std::int64_t updates_undone = 0;
  // Periodic snapshots and checkpoints that could not be written (a full
  // disk): training went on, the next interval tried again.
  std::int64_t snapshot_write_failures = 0;
  std::int64_t checkpoint_write_failures = 0;
};

struct LearnerLoopSummary {
  LearnerLoopCounters counters;
  std::string final_snapshot;    // path
  std::string final_checkpoint;  // path
  double wall_seconds = 0.0;     // of this invocation
  bool stopped_early = false;
};

class LearnerLoop {
 public:
  // Validates the config (std::invalid_argument / common::ConfigError),
  // prepares RUN_DIR (std::runtime_error when it cannot be written) and,
  // with options.resume, loads the newest checkpoint (std::runtime_error
  // when there is none or it belongs to another run or config). `model` and
  // `layout` are what the snapshots record.
  LearnerLoop(const TrainConfig& config, LearnerLoopOptions options,
              const envs::ModelDescription& model, const envs::ObservationLayout& layout);
  ~LearnerLoop();
  LearnerLoop(const LearnerLoop&) = delete;
  LearnerLoop& operator=(const LearnerLoop&) = delete;

  // Each new policy version, before anything acts on it.
  std::function<void(const policy::PolicySnapshot&, std::uint64_t version)> on_publish;
  // Each snapshot file written (RUN_DIR/snapshots/policy-<version>.pb).
  std::function<void(const policy::PolicySnapshot&, const std::string& path)> on_snapshot;

  // Publishes the first version (the initial actor, or the resumed one).
  void start();

  // ---- data in ---------------------------------------------------------------
  // Whether the rate limiter takes more data now (false: the learner is
  // behind; leave the data where it is and run updates).
  bool can_insert() const;
  // Observations for the normaliser (columns; a no-op when it is off).
  void observe(const Eigen::Ref<const Eigen::MatrixXf>& observations);
  void insert(const float* obs, const float* action, float reward, const float* next_obs,
              float discount);
  // Env steps behind the transitions inserted (hindsight copies ride free).
  void add_env_steps(std::int64_t n);
  // A finished training episode; env_steps and wall_seconds are filled in.
  void episode_end(EpisodeRecord record);
  // Writes the episodes appended so far (call after each batch).
  void flush_episodes();
  // Updates since the weights that acted in the newest batch were published
  // (freefloat_learner_ingest_lag_updates).
  void note_acting_version(std::uint64_t version);

  // ---- work ------------------------------------------------------------------
  // Updates while the limiter allows, for at most `budget`; publishes a new
  // version every publish_every_updates. Returns the updates run.
  int run_updates(std::chrono::duration<double> budget);
  // A snapshot when its env-step interval has passed, a checkpoint when its
  // time has, the metrics series and a metrics.jsonl line when due.
  void tick();
  bool budget_reached() const;
  // Records an evaluation of snapshot `snapshot` (scored by an inline or a
  // remote evaluator): eval/policy-<N>.json, snapshots/best when it ranks
  // first, and an "evaluation" line in metrics.jsonl. The run directory is
  // the loop's alone, so no other process writes it. Failed writes of the
  // metrics line are logged, not thrown (metrics never stop a run); a
  // failed evaluation file or best snapshot throws std::runtime_error.
  BestUpdate record_evaluation(const policy::PolicySnapshot& snapshot,
                               const evaluator::EvalSummary& eval);
  // Final snapshot and checkpoint, episodes and metrics flushed, then
  // summary.json with the keys of `extra_summary` added (called after the
  // final snapshot; it returns a JSON object's text).
  LearnerLoopSummary finish(bool stopped_early,
                            const std::function<std::string()>& extra_summary = {});

  // ---- state -----------------------------------------------------------------
  LearnerLoopCounters counters() const;
  double recent_success_rate() const;  // last 100 training episodes (with noise)
  double busy_ratio() const;           // share of wall time in updates, last ~2 s
  const learner::UpdateStats& last_update() const;
  const learner::ReplayBuffer& replay() const;
  learner::Ddpg& ddpg();  // the single-process trainer acts with it
  const learner::Ddpg& ddpg() const;
  const std::string& run_id() const;
  const TrainConfig& config() const;
  // The registry behind RUN_DIR/metrics.jsonl; services add their series.
  metrics::MetricsRegistry& metrics();
  std::uint32_t resumes() const;
  // The checkpoint this loop resumed from (empty when it did not).
  const std::string& resumed_from() const;
  // The last known learner wall time (whole run).
  double wall_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::training
