#include "freefloat/policy/random_policy.hpp"

#include "freefloat/common/random.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::policy {

PolicySnapshot make_random_snapshot(const RandomPolicyOptions& o) {
  if (o.observation_size < 1 || o.action_size < 1) {
    throw std::invalid_argument("random policy needs observation_size and action_size >= 1 (got " +
                                std::to_string(o.observation_size) + ", " +
                                std::to_string(o.action_size) + ")");
  }
  for (const int h : o.hidden) {
    if (h < 1)
      throw std::invalid_argument("random policy hidden layer size " + std::to_string(h) +
                                  " (must be >= 1)");
  }
  common::Rng rng(o.seed);
  PolicySnapshot s;
  int inputs = o.observation_size;
  std::vector<int> sizes = o.hidden;
  sizes.push_back(o.action_size);
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const int outputs = sizes[i];
    DenseLayer layer;
    layer.weight.resize(outputs, inputs);
    layer.bias.resize(outputs);
    const double bound = std::sqrt(6.0 / (inputs + outputs));
    for (Eigen::Index k = 0; k < layer.weight.size(); ++k) {
      layer.weight.data()[k] = static_cast<float>(rng.uniform(-bound, bound));
    }
    for (Eigen::Index k = 0; k < layer.bias.size(); ++k) {
      layer.bias(k) = static_cast<float>(rng.uniform(-0.1, 0.1));
    }
    layer.activation = i + 1 == sizes.size() ? Activation::kTanh : Activation::kRelu;
    s.network.layers.push_back(std::move(layer));
    inputs = outputs;
  }
  if (o.normalizer) {
    s.normalizer.mean.resize(o.observation_size);
    s.normalizer.stddev.resize(o.observation_size);
    for (int k = 0; k < o.observation_size; ++k) {
      s.normalizer.mean(k) = static_cast<float>(rng.uniform(-1.0, 1.0));
      s.normalizer.stddev(k) = static_cast<float>(rng.uniform(0.5, 2.0));
    }
    s.normalizer.clip = 5.0f;
  }
  s.torque_limits = Eigen::VectorXf::Constant(o.action_size, o.torque_limit);

  SnapshotMetadata& m = s.metadata;
  m.model_name = "random";
  m.model_description =
      "# random policy for tests and benchmarks, seed " + std::to_string(o.seed) + "\n";
  m.scenario_name = "none";
  for (int k = 0; k < o.observation_size; ++k)
    m.observation_names.push_back("obs_" + std::to_string(k));
  for (int k = 0; k < o.action_size; ++k) {
    // Appending (not "u" + ...) sidesteps a GCC 12 -Wrestrict false positive.
    std::string name = "u";
    name += std::to_string(k + 1);
    m.action_names.push_back(std::move(name));
  }
  m.run_id = "random-" + std::to_string(o.seed);
  return s;
}

}  // namespace freefloat::policy
