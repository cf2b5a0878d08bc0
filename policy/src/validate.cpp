#include "validate.hpp"

#include <cmath>
#include <sstream>
#include <string>

namespace freefloat::policy::detail {
namespace {

// First non-finite entry of a float array as "index i is v", or "".
template <typename Derived>
std::string first_non_finite(const Eigen::DenseBase<Derived>& values) {
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    const float v = values(i);
    if (!std::isfinite(v)) {
      std::ostringstream os;
      os << "element " << i << " is " << v;
      return os.str();
    }
  }
  return {};
}

}  // namespace

std::string check_decision_interval(int decision_interval) {
  if (decision_interval >= 1 && decision_interval <= kMaxDecisionInterval) return {};
  return "decision interval is " + std::to_string(decision_interval) +
         " control steps (allowed: 1 to " + std::to_string(kMaxDecisionInterval) + ")";
}

const char* activation_name(Activation activation) {
  switch (activation) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kRelu:
      return "relu";
    case Activation::kTanh:
      return "tanh";
  }
  return "unknown";
}

std::string check_policy_parts(const NetworkWeights& network, const NormalizerState& normalizer,
                               const Eigen::VectorXf& torque_limits,
                               const RateFeedback& rate_feedback) {
  std::ostringstream os;
  if (network.layers.empty()) return "the network has no layers (need at least one)";
  for (std::size_t i = 0; i < network.layers.size(); ++i) {
    const DenseLayer& layer = network.layers[i];
    if (layer.weight.rows() < 1 || layer.weight.cols() < 1) {
      os << "layer " << i << " has an empty weight matrix (" << layer.weight.rows() << " x "
         << layer.weight.cols() << ")";
      return os.str();
    }
    if (i > 0 && layer.weight.cols() != network.layers[i - 1].weight.rows()) {
      os << "layer sizes do not chain: layer " << i - 1 << " has "
         << network.layers[i - 1].weight.rows() << " outputs but layer " << i << " takes "
         << layer.weight.cols() << " inputs";
      return os.str();
    }
    if (layer.bias.size() != layer.weight.rows()) {
      os << "layer " << i << " has " << layer.bias.size() << " biases for " << layer.weight.rows()
         << " outputs (need one per output)";
      return os.str();
    }
    if (const std::string bad = first_non_finite(layer.weight.reshaped()); !bad.empty()) {
      os << "layer " << i << " weight " << bad << " (weights must be finite)";
      return os.str();
    }
    if (const std::string bad = first_non_finite(layer.bias); !bad.empty()) {
      os << "layer " << i << " bias " << bad << " (biases must be finite)";
      return os.str();
    }
    const auto a = static_cast<int>(layer.activation);
    if (a < static_cast<int>(Activation::kIdentity) || a > static_cast<int>(Activation::kTanh)) {
      os << "layer " << i << " has unknown activation code " << a
         << " (allowed: identity, relu, tanh)";
      return os.str();
    }
  }
  if (network.layers.back().activation != Activation::kTanh) {
    os << "the output layer (layer " << network.layers.size() - 1 << ") has activation "
       << activation_name(network.layers.back().activation)
       << "; it must be tanh so that actions lie in [-1, 1]";
    return os.str();
  }

  const int inputs = network.input_size();
  const int outputs = network.output_size();
  const bool empty_normalizer = normalizer.mean.size() == 0 && normalizer.stddev.size() == 0;
  if (!empty_normalizer) {
    if (normalizer.mean.size() != inputs || normalizer.stddev.size() != inputs) {
      os << "normaliser has " << normalizer.mean.size() << " means and " << normalizer.stddev.size()
         << " standard deviations for " << inputs
         << " network inputs (need one each per input, or none)";
      return os.str();
    }
    if (const std::string bad = first_non_finite(normalizer.mean); !bad.empty()) {
      os << "normaliser mean " << bad << " (must be finite)";
      return os.str();
    }
    for (Eigen::Index i = 0; i < inputs; ++i) {
      if (!(normalizer.stddev(i) > 0.0f) || !std::isfinite(normalizer.stddev(i))) {
        os << "normaliser stddev element " << i << " is " << normalizer.stddev(i)
           << " (must be finite and > 0)";
        return os.str();
      }
    }
    if (!(normalizer.clip > 0.0f) || !std::isfinite(normalizer.clip)) {
      os << "normaliser clip is " << normalizer.clip << " (must be finite and > 0)";
      return os.str();
    }
  }

  if (torque_limits.size() != outputs) {
    os << "there are " << torque_limits.size() << " torque limits for " << outputs
       << " network outputs (need one per joint)";
    return os.str();
  }
  for (Eigen::Index i = 0; i < outputs; ++i) {
    if (!(torque_limits(i) > 0.0f) || !std::isfinite(torque_limits(i))) {
      os << "torque limit " << i << " is " << torque_limits(i) << " N*m (must be finite and > 0)";
      return os.str();
    }
  }
  if (rate_feedback.empty()) return {};
  if (rate_feedback.gain.size() != outputs ||
      rate_feedback.observation_index.size() != static_cast<std::size_t>(outputs)) {
    os << "rate feedback has " << rate_feedback.gain.size() << " gains and "
       << rate_feedback.observation_index.size() << " observation indices for " << outputs
       << " network outputs (need one each per output, or none)";
    return os.str();
  }
  for (int k = 0; k < outputs; ++k) {
    const float g = rate_feedback.gain(k);
    if (!(g >= 0.0f) || !std::isfinite(g)) {
      os << "rate feedback gain " << k << " is " << g << " (must be finite and >= 0)";
      return os.str();
    }
    const int index = rate_feedback.observation_index[static_cast<std::size_t>(k)];
    if (index < 0 || index >= inputs) {
      os << "rate feedback of output " << k << " reads observation element " << index
         << ", outside the " << inputs << " network inputs";
      return os.str();
    }
  }
  return {};
}

}  // namespace freefloat::policy::detail
