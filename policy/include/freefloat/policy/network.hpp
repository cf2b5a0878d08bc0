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

}  // namespace freefloat::policy
