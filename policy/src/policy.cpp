#include "freefloat/policy/policy.hpp"

#include "freefloat/policy/snapshot.hpp"
#include "gemm.hpp"
#include "validate.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace freefloat::policy {

struct PolicyWorkspace::Impl {
  int input_size = 0;
  std::vector<Eigen::Index> layer_sizes;  // outputs per layer, to match the policy
  int capacity = 0;
  // Single observation: normalised input and one activation vector per layer.
  Eigen::VectorXf x;
  std::vector<Eigen::VectorXf> h;
  // Batch chunk: the same, one column per observation, plus GEMM buffers.
  Eigen::MatrixXf xb;
  std::vector<Eigen::MatrixXf> hb;
  std::vector<std::unique_ptr<detail::PreallocatedGemm>> gemm;
};

PolicyWorkspace::PolicyWorkspace(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PolicyWorkspace::PolicyWorkspace(PolicyWorkspace&&) noexcept = default;
PolicyWorkspace& PolicyWorkspace::operator=(PolicyWorkspace&&) noexcept = default;
PolicyWorkspace::~PolicyWorkspace() = default;
int PolicyWorkspace::batch_capacity() const { return impl_ ? impl_->capacity : 0; }

namespace {

template <typename Derived>
void apply_activation(Activation activation, Eigen::MatrixBase<Derived>& h) {
  switch (activation) {
    case Activation::kIdentity:
      break;
    case Activation::kRelu:
      h = h.cwiseMax(0.0f);
      break;
    case Activation::kTanh:
      h = h.array().tanh().matrix();
      break;
  }
}

}  // namespace

Policy::Policy(NetworkWeights network, NormalizerState normalizer, Eigen::VectorXf torque_limits,
               RateFeedback rate_feedback, int decision_interval)
    : network_(std::move(network)),
      normalizer_(std::move(normalizer)),
      torque_limits_(std::move(torque_limits)),
      rate_feedback_(std::move(rate_feedback)),
      decision_interval_(decision_interval) {
  std::string problem =
      detail::check_policy_parts(network_, normalizer_, torque_limits_, rate_feedback_);
  if (problem.empty()) problem = detail::check_decision_interval(decision_interval_);
  if (!problem.empty()) throw std::invalid_argument("invalid policy: " + problem);
  has_normalizer_ = normalizer_.mean.size() > 0;
}

Policy::Policy(const PolicySnapshot& snapshot)
    : Policy(snapshot.network, snapshot.normalizer, snapshot.torque_limits, snapshot.rate_feedback,
             snapshot.decision_interval) {}

PolicyWorkspace Policy::make_workspace(int batch_capacity) const {
  if (batch_capacity < 1) {
    throw std::invalid_argument("policy workspace batch capacity is " +
                                std::to_string(batch_capacity) + " (must be >= 1)");
  }
  auto impl = std::make_unique<PolicyWorkspace::Impl>();
  impl->input_size = observation_size();
  impl->capacity = batch_capacity;
  impl->x.resize(observation_size());
  impl->xb.resize(observation_size(), batch_capacity);
  for (const DenseLayer& layer : network_.layers) {
    impl->layer_sizes.push_back(layer.weight.rows());
    impl->h.emplace_back(layer.weight.rows());
    impl->hb.emplace_back(layer.weight.rows(), batch_capacity);
    impl->gemm.push_back(std::make_unique<detail::PreallocatedGemm>(
        layer.weight.rows(), batch_capacity, layer.weight.cols()));
  }
  return PolicyWorkspace(std::move(impl));
}

void Policy::check_workspace(const PolicyWorkspace& ws) const {
  bool ok = ws.impl_ && ws.impl_->input_size == observation_size() &&
            ws.impl_->layer_sizes.size() == network_.layers.size();
  for (std::size_t i = 0; ok && i < network_.layers.size(); ++i) {
    ok = ws.impl_->layer_sizes[i] == network_.layers[i].weight.rows();
  }
  if (!ok) {
    throw std::invalid_argument(
        "policy workspace was made for a policy of other layer sizes (or moved from); "
        "create it with this policy's make_workspace()");
  }
}

namespace {

void check_size(Eigen::Index got, int want, const char* what) {
  if (got != want) {
    std::ostringstream os;
    os << what << " has " << got << " values; the policy needs " << want;
    throw std::invalid_argument(os.str());
  }
}

template <typename Derived>
void check_finite(const Eigen::DenseBase<Derived>& obs, Eigen::Index column_offset) {
  if (obs.allFinite()) return;
  for (Eigen::Index c = 0; c < obs.cols(); ++c) {
    for (Eigen::Index r = 0; r < obs.rows(); ++r) {
      if (!std::isfinite(static_cast<double>(obs(r, c)))) {
        std::ostringstream os;
        os << "observation element " << r;
        if (obs.cols() > 1 || column_offset > 0) os << " of batch column " << c + column_offset;
        os << " is " << obs(r, c) << " (observations must be finite numbers)";
        throw std::invalid_argument(os.str());
      }
    }
  }
}

}  // namespace

void Policy::forward_single(PolicyWorkspace::Impl& ws, Eigen::Ref<Eigen::VectorXf> out) const {
  check_size(out.size(), action_size(), "action output");
  if (has_normalizer_) {
    ws.x = ((ws.x - normalizer_.mean).cwiseQuotient(normalizer_.stddev))
               .cwiseMax(-normalizer_.clip)
               .cwiseMin(normalizer_.clip);
  }
  const Eigen::VectorXf* in = &ws.x;
  for (std::size_t i = 0; i < network_.layers.size(); ++i) {
    const DenseLayer& layer = network_.layers[i];
    Eigen::VectorXf& h = ws.h[i];
    h.noalias() = layer.weight * *in;
    h += layer.bias;
    apply_activation(layer.activation, h);
    in = &h;
  }
  out = *in;
}

// raw_obs: observations (one per column), actions: the network outputs of
// the same columns, in place.
template <typename Obs, typename Out>
void Policy::apply_rate_feedback(const Obs& raw_obs, Out& actions) const {
  if (rate_feedback_.empty()) return;
  for (Eigen::Index c = 0; c < actions.cols(); ++c) {
    for (Eigen::Index k = 0; k < actions.rows(); ++k) {
      const auto index =
          static_cast<Eigen::Index>(rate_feedback_.observation_index[static_cast<std::size_t>(k)]);
      const float rate = static_cast<float>(raw_obs(index, c));
      actions(k, c) = std::clamp(actions(k, c) - rate_feedback_.gain(k) * rate, -1.0f, 1.0f);
    }
  }
}

void Policy::decide(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
                    PolicyWorkspace& ws) const {
  check_workspace(ws);
  check_size(obs.size(), observation_size(), "observation");
  check_finite(obs, 0);
  ws.impl_->x = obs;
  forward_single(*ws.impl_, out);
}

void Policy::decide(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
                    PolicyWorkspace& ws) const {
  check_workspace(ws);
  check_size(obs.size(), observation_size(), "observation");
  check_finite(obs, 0);
  ws.impl_->x = obs.cast<float>();
  check_finite(ws.impl_->x, 0);  // a finite double can overflow float
  forward_single(*ws.impl_, out);
}

void Policy::apply_feedback(const Eigen::Ref<const Eigen::VectorXf>& obs,
                            Eigen::Ref<Eigen::VectorXf> action) const {
  check_size(obs.size(), observation_size(), "observation");
  check_size(action.size(), action_size(), "action");
  apply_rate_feedback(obs, action);
}

void Policy::apply_feedback(const Eigen::Ref<const Eigen::VectorXd>& obs,
                            Eigen::Ref<Eigen::VectorXf> action) const {
  check_size(obs.size(), observation_size(), "observation");
  check_size(action.size(), action_size(), "action");
  apply_rate_feedback(obs, action);
}

void Policy::act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
                 PolicyWorkspace& ws) const {
  decide(obs, out, ws);
  apply_rate_feedback(obs, out);
}

void Policy::act(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
                 PolicyWorkspace& ws) const {
  decide(obs, out, ws);
  apply_rate_feedback(obs, out);
}

void Policy::torques(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
                     PolicyWorkspace& ws) const {
  act(obs, out, ws);
  out.array() *= torque_limits_.array();
}

void Policy::torques(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
                     PolicyWorkspace& ws) const {
  act(obs, out, ws);
  out.array() *= torque_limits_.array();
}

void Policy::act_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs,
                       Eigen::Ref<Eigen::MatrixXf> out, PolicyWorkspace& ws) const {
  decide_batch(obs, out, ws);
  apply_rate_feedback(obs, out);
}

void Policy::decide_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs,
                          Eigen::Ref<Eigen::MatrixXf> out, PolicyWorkspace& ws) const {
  check_workspace(ws);
  check_size(obs.rows(), observation_size(), "each observation column");
  if (out.rows() != action_size() || out.cols() != obs.cols()) {
    std::ostringstream os;
    os << "batch output is " << out.rows() << " x " << out.cols() << "; it must be "
       << action_size() << " x " << obs.cols() << " (actions x observations)";
    throw std::invalid_argument(os.str());
  }
  check_finite(obs, 0);
  PolicyWorkspace::Impl& w = *ws.impl_;
  for (Eigen::Index start = 0; start < obs.cols(); start += w.capacity) {
    const Eigen::Index n = std::min<Eigen::Index>(w.capacity, obs.cols() - start);
    auto x = w.xb.leftCols(n);
    if (has_normalizer_) {
      x = ((obs.middleCols(start, n).colwise() - normalizer_.mean).array().colwise() /
           normalizer_.stddev.array())
              .cwiseMax(-normalizer_.clip)
              .cwiseMin(normalizer_.clip)
              .matrix();
    } else {
      x = obs.middleCols(start, n);
    }
    for (std::size_t i = 0; i < network_.layers.size(); ++i) {
      const DenseLayer& layer = network_.layers[i];
      auto h = w.hb[i].leftCols(n);
      h.colwise() = layer.bias;
      if (i == 0) {
        w.gemm[i]->accumulate(layer.weight, x, h);
      } else {
        w.gemm[i]->accumulate(layer.weight, w.hb[i - 1].leftCols(n), h);
      }
      apply_activation(layer.activation, h);
    }
    out.middleCols(start, n) = w.hb.back().leftCols(n);
  }
}

void Policy::torques_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs,
                           Eigen::Ref<Eigen::MatrixXf> out, PolicyWorkspace& ws) const {
  act_batch(obs, out, ws);
  out.array().colwise() *= torque_limits_.array();
}

Controller::Controller(const Policy& policy)
    : policy_(&policy), decision_(Eigen::VectorXf::Zero(policy.action_size())) {}

void Controller::reset() { steps_since_decision_ = 0; }

template <typename Obs>
void Controller::step(const Obs& obs, Eigen::Ref<Eigen::VectorXf> out, PolicyWorkspace& ws) {
  check_size(out.size(), policy_->action_size(), "action output");
  if (steps_since_decision_ == 0) policy_->decide(obs, decision_, ws);
  if (++steps_since_decision_ >= policy_->decision_interval()) steps_since_decision_ = 0;
  out = decision_;
  policy_->apply_feedback(obs, out);
}

void Controller::act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
                     PolicyWorkspace& ws) {
  step(obs, out, ws);
}

void Controller::act(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
                     PolicyWorkspace& ws) {
  step(obs, out, ws);
}

void Controller::torques(const Eigen::Ref<const Eigen::VectorXf>& obs,
                         Eigen::Ref<Eigen::VectorXf> out, PolicyWorkspace& ws) {
  step(obs, out, ws);
  out.array() *= policy_->torque_limits().array();
}

void Controller::torques(const Eigen::Ref<const Eigen::VectorXd>& obs,
                         Eigen::Ref<Eigen::VectorXf> out, PolicyWorkspace& ws) {
  step(obs, out, ws);
  out.array() *= policy_->torque_limits().array();
}

}  // namespace freefloat::policy
