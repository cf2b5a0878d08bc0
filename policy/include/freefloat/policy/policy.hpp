// Inference of a trained actor: normalise the observation, run the MLP,
// return actions in [-1, 1] or joint torques in N*m.
//
//   freefloat::policy::Policy policy(freefloat::policy::load_snapshot("policy-12.pb"));
//   auto ws = policy.make_workspace();          // one per thread
//   Eigen::VectorXf tau(policy.action_size());
//   policy.torques(obs, tau, ws);                // obs: policy.observation_size() values
//
// Pipeline (the same in the ONNX and C exports, see export.hpp):
//   x = clamp((obs - mean) / stddev, -clip, clip)    (skipped without a normaliser)
//   h = act_i(W_i h + b_i) for each layer            (last layer: tanh)
//   action = h in [-1, 1]                             (no rate feedback), or
//   action_k = clamp(h_k - g_k * obs[i_k], -1, 1)     (RateFeedback, network.hpp)
//   torque = torque_limit .* action                   (spec.md section 3)
//
// With a decision interval K > 1 (a snapshot's decision_interval), h is
// computed on every K-th control step only and held in between, while the
// rate feedback still acts on every step: run such a policy through a
// Controller (below), which keeps that state per episode. Policy::act is
// the K = 1 function.
//
// Threads: a Policy is immutable after construction, so any number of threads
// may call its const methods at once, each with its own PolicyWorkspace. A
// workspace holds all scratch memory: calls allocate nothing on the heap.
// Inputs are checked on every call (size, NaN/Inf); bad input throws
// std::invalid_argument naming the index and value.
#pragma once

#include "freefloat/policy/network.hpp"

#include <Eigen/Core>

#include <memory>

namespace freefloat::policy {

struct PolicySnapshot;
class Policy;

// Scratch memory for one thread's forward passes. Create with
// Policy::make_workspace(); it is tied to that policy's layer sizes.
class PolicyWorkspace {
 public:
  PolicyWorkspace(PolicyWorkspace&&) noexcept;
  PolicyWorkspace& operator=(PolicyWorkspace&&) noexcept;
  ~PolicyWorkspace();
  // Observations per internal batch chunk (larger batches run in chunks).
  int batch_capacity() const;

 private:
  friend class Policy;
  struct Impl;
  explicit PolicyWorkspace(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class Policy {
 public:
  // Validates the parts (the same checks as load_snapshot: layer sizes chain,
  // finite weights, output layer tanh, stddev > 0, one positive finite
  // limit per output); throws std::invalid_argument naming what is wrong.
  // An empty normaliser (no mean, no stddev) means "no normalisation"; an
  // empty rate feedback means none.
  Policy(NetworkWeights network, NormalizerState normalizer, Eigen::VectorXf torque_limits,
         RateFeedback rate_feedback = {}, int decision_interval = 1);
  explicit Policy(const PolicySnapshot& snapshot);

  int observation_size() const { return network_.input_size(); }
  int action_size() const { return network_.output_size(); }
  const NetworkWeights& network() const { return network_; }
  const NormalizerState& normalizer() const { return normalizer_; }
  const Eigen::VectorXf& torque_limits() const { return torque_limits_; }
  const RateFeedback& rate_feedback() const { return rate_feedback_; }
  // Control steps each network decision is held for (1 = every step).
  int decision_interval() const { return decision_interval_; }

  // Scratch for this policy; batch_capacity is the chunk size of act_batch
  // (memory grows with it; any batch size works with any capacity).
  PolicyWorkspace make_workspace(int batch_capacity = 256) const;

  // One observation -> actions in [-1, 1] / torques in N*m. `out` must have
  // action_size() elements. The double overload converts without allocating.
  void act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
           PolicyWorkspace& ws) const;
  void act(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
           PolicyWorkspace& ws) const;
  void torques(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
               PolicyWorkspace& ws) const;
  void torques(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
               PolicyWorkspace& ws) const;

  // A batch, one observation per column: obs is observation_size() x N, out
  // is action_size() x N. Gives the same values as N single calls (to float
  // rounding: the batch path uses a matrix-matrix product). Row-major
  // N x D matrices (EnvPool's layout) are passed as m.transpose(), no copy.
  void act_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::Ref<Eigen::MatrixXf> out,
                 PolicyWorkspace& ws) const;
  void torques_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::Ref<Eigen::MatrixXf> out,
                     PolicyWorkspace& ws) const;

  // The network's decision h alone (its tanh output, no rate feedback), for
  // one observation or a batch (shapes as act / act_batch).
  // act(obs) == apply_feedback(obs, decide(obs)).
  void decide(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
              PolicyWorkspace& ws) const;
  void decide(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
              PolicyWorkspace& ws) const;
  void decide_batch(const Eigen::Ref<const Eigen::MatrixXf>& obs, Eigen::Ref<Eigen::MatrixXf> out,
                    PolicyWorkspace& ws) const;
  // In place: action_k = clamp(action_k - g_k * obs[i_k], -1, 1) on the raw
  // observation; nothing without rate feedback.
  void apply_feedback(const Eigen::Ref<const Eigen::VectorXf>& obs,
                      Eigen::Ref<Eigen::VectorXf> action) const;
  void apply_feedback(const Eigen::Ref<const Eigen::VectorXd>& obs,
                      Eigen::Ref<Eigen::VectorXf> action) const;

 private:
  void check_workspace(const PolicyWorkspace& ws) const;
  void forward_single(PolicyWorkspace::Impl& ws, Eigen::Ref<Eigen::VectorXf> out) const;
  template <typename Obs, typename Out>
  void apply_rate_feedback(const Obs& raw_obs, Out& actions) const;

  NetworkWeights network_;
  NormalizerState normalizer_;
  Eigen::VectorXf torque_limits_;
  RateFeedback rate_feedback_;
  int decision_interval_ = 1;
  bool has_normalizer_ = false;
};

// One episode of a policy on the control clock (spec §3's 25 ms step): the
// network decides on the first act() after reset() and then on every
// decision_interval()-th call, its decision is held in between, and the
// rate feedback acts on every call with the current observation. With a
// decision interval of 1, act() is Policy::act. Evaluation, the bridge's
// mission simulation and `evaluate` run every policy through one.
//
//   policy::Controller controller(policy);
//   controller.reset();                          // at every episode start
//   controller.act(obs, action, ws);             // every control step
//
// Keeps a pointer to `policy`, which must outlive it. Not thread-safe (one
// per episode being run); act() allocates nothing.
class Controller {
 public:
  explicit Controller(const Policy& policy);
  void reset();
  // Whether the next act() runs the network.
  bool decides_next() const { return steps_since_decision_ == 0; }
  void act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
           PolicyWorkspace& ws);
  void act(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
           PolicyWorkspace& ws);
  void torques(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> out,
               PolicyWorkspace& ws);
  void torques(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out,
               PolicyWorkspace& ws);

 private:
  template <typename Obs>
  void step(const Obs& obs, Eigen::Ref<Eigen::VectorXf> out, PolicyWorkspace& ws);

  const Policy* policy_;
  Eigen::VectorXf decision_;
  int steps_since_decision_ = 0;
};

}  // namespace freefloat::policy
