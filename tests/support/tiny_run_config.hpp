// The smallest training run the multi-process tests start (tests/services,
// tests/bridge): 3-DOF fixed-base reach, tiny networks and suites, so a
// learner writes snapshots and checkpoints within seconds.
#pragma once

#include <string>

namespace freefloat::testing_support {

// Evaluations (and so snapshots) every `evaluate_every_env_steps`, a
// checkpoint every `checkpoint_every_seconds`.
inline std::string tiny_run_config(int evaluate_every_env_steps, double checkpoint_every_seconds) {
  return R"(scenario: reach3-fixed-base
seed: 7
envs: 2
max_env_steps: 0
learning_starts: 256
random_steps: 256
updates_per_env_step: 0.25
report_seconds: 0.5
learner:
  hidden: [16, 16]
  batch_size: 32
evaluation:
  every_env_steps: )" +
         std::to_string(evaluate_every_env_steps) + R"(
  episodes: 2
  seed: 1000
checkpoint:
  every_seconds: )" +
         std::to_string(checkpoint_every_seconds) + R"(
  keep: 2
)";
}

}  // namespace freefloat::testing_support
