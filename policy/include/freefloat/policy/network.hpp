// The data of a feed-forward network, shared by inference (policy/) and
// training (learner/). Inference-only code never depends on the learner; the
// learner exports its trained actor into these types for snapshots.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace freefloat::policy {

enum class Activation { kIdentity, kRelu, kTanh };

// y = activation(weight * x + bias); weight is (outputs x inputs).
struct DenseLayer {
  Eigen::MatrixXf weight;
  Eigen::VectorXf bias;
  Activation activation = Activation::kIdentity;
};

struct NetworkWeights {
  std::vector<DenseLayer> layers;
  int input_size() const {
    return layers.empty() ? 0 : static_cast<int>(layers.front().weight.cols());
  }
  int output_size() const {
    return layers.empty() ? 0 : static_cast<int>(layers.back().weight.rows());
  }
};

// Observation normaliser frozen from training statistics:
// x_norm = clamp((x - mean) / stddev, -clip, +clip), per element.
struct NormalizerState {
  Eigen::VectorXf mean;
  Eigen::VectorXf stddev;
  float clip = 5.0f;
};

// Joint-rate feedback, part of the policy function (docs/learning.md, "Rate
// feedback in the policy"): per action k,
//   action_k = clamp(h_k - gain_k * obs[observation_index_k], -1, 1)
// where h is the network's tanh output and obs the raw (not normalised)
// observation. The learner uses it with the joint rates dq_k, so a fixed
// damping term in action units per rad/s sits under the learned part: the
// network need not learn to cancel the rate it itself causes on a light
// joint (ffsm6's wrist roll). Empty (no gains) means no feedback.
struct RateFeedback {
  std::vector<int> observation_index;  // one per action
  Eigen::VectorXf gain;                // one per action, finite, >= 0
  bool empty() const { return gain.size() == 0 && observation_index.empty(); }
};

// The most control steps one network decision may be held for (Controller,
// policy.hpp); at 25 ms per step, 25 s.
inline constexpr int kMaxDecisionInterval = 1000;

}  // namespace freefloat::policy
