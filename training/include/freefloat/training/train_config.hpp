// A training run's configuration: what to train on, how long, how to learn.
//
// Read from YAML (configs/*.yaml; format and every default in
// docs/configuration.md). Every key is optional; unknown keys are errors that
// name them. Example:
//
//   scenario: reach3-fixed-base        # spec §5 name, or a scenario file
//   scenario_overrides:                # same keys as a scenario file
//     target_position: {lo: [0.9, -0.4, 0.6], hi: [1.5, 0.4, 1.3]}
//   seed: 1
//   envs: 8
//   max_env_steps: 200000
//   learner: {batch_size: 128, normalize_observations: true}
//   exploration: {noise: gaussian, sigma: 0.2, random_steps: 5000}
//   evaluation: {every_env_steps: 20000, episodes: 20, seed: 1000}
//   checkpoint: {every_seconds: 60, replay: false, keep: 2}
//   snapshots: {keep_last: 50, keep_every: 10}
#pragma once

#include "freefloat/actors/collector.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/learner/options.hpp"
#include "freefloat/training/snapshot_retention.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace freefloat::training {

struct EvaluationOptions {
  std::int64_t every_env_steps = 20000;  // evaluate (and snapshot) this often; 0 = only at the end
  int episodes = 20;                     // episodes per evaluation suite
  std::uint64_t seed = 1000;  // suite seed, fixed for the whole run (comparable snapshots)
};

// Learner checkpoints (training/checkpoint.hpp, docs/operations.md).
struct CheckpointOptions {
  double every_seconds =
      60.0;             // wall-clock interval of the cluster learner; 0 = only at a clean stop
  bool replay = false;  // include the replay buffer (large: capacity x (2 obs + act + 2) floats)
  int keep = 2;         // newest checkpoints kept (>= 2 so a torn newest has a fallback)
};

struct TrainConfig {
  std::string scenario_name = "random-target";  // spec §5 name or a scenario file path
  std::string scenario_overrides_yaml;          // applied on top (same keys as a scenario file)
  envs::ScenarioConfig scenario;                // resolved: the named scenario plus overrides

  std::uint64_t seed = 0;               // everything derives from it
  std::int64_t max_env_steps = 200000;  // budget in env steps (all envs); 0 = unlimited
  double max_minutes = 0.0;             // wall-clock budget; 0 = unlimited
  double updates_per_env_step = 1.0;    // learner updates per inserted transition (Reverb's
                                        // samples-per-insert divided by the batch size)
  std::int64_t learning_starts = 5000;  // transitions in replay before the first update
  double report_seconds = 2.0;          // progress line and metrics.jsonl interval

  actors::CollectorOptions collector;  // envs, threads, noise, n-step, random warm-up
  learner::LearnerOptions learner;     // networks, DDPG/TD3, replay (spec §6)
  EvaluationOptions evaluation;
  CheckpointOptions checkpoint;
  SnapshotRetentionOptions snapshots;  // which versioned snapshots stay on disk

  std::string source;  // where it was read from
};

// A config with every default, for `scenario`.
TrainConfig default_train_config(const std::string& scenario = "random-target");
// Parses YAML text / a file; throws common::ConfigError naming key, value, range.
TrainConfig parse_train_config(const std::string& yaml_text, const std::string& source);
TrainConfig load_train_config(const std::string& path);
// Re-resolves `scenario` from scenario_name + scenario_overrides_yaml (after a
// caller changed either, e.g. from the command line).
void resolve_scenario(TrainConfig& config);
// The resolved config as YAML (written to RUN_DIR/config.yaml) and its hash
// (hex, recorded in snapshots: the same text gives the same hash).
std::string to_yaml(const TrainConfig& config);
std::string config_hash(const TrainConfig& config);

// What differs between two configs as they would be written (to_yaml), one
// entry per key, e.g. "learner.batch_size: 32 in the run, 64 given" (`a` is
// "the run", `b` "given"). The budgets max_env_steps and max_minutes are left
// out: `train --resume` takes new budgets without changing the run's config.
std::vector<std::string> config_differences(const TrainConfig& run, const TrainConfig& given);

}  // namespace freefloat::training
