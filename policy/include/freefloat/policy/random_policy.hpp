// Seeded random snapshots of any size, for tests, benchmarks and examples.
// Weights are uniform in +-sqrt(6 / (inputs + outputs)) (Glorot), biases in
// +-0.1, normaliser mean in +-1 and stddev in [0.5, 2], and metadata is
// filled with placeholders ("obs_0", ..., "u1", ...), so the result passes
// validate_snapshot and can be saved, loaded and exported.
#pragma once

#include "freefloat/policy/snapshot.hpp"

#include <cstdint>
#include <vector>

namespace freefloat::policy {

struct RandomPolicyOptions {
  int observation_size = 32;
  int action_size = 6;
  std::vector<int> hidden = {400, 300};  // ReLU layers; output layer tanh
  std::uint64_t seed = 1;
  bool normalizer = true;     // false: empty normaliser
  float torque_limit = 6.0f;  // N*m, every joint
};

// Throws std::invalid_argument for sizes < 1.
PolicySnapshot make_random_snapshot(const RandomPolicyOptions& options);

}  // namespace freefloat::policy
