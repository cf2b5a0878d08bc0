// DDPG (Lillicrap et al. 2016; the dissertation's Table 4.1) and, as an
// option, TD3 (Fujimoto et al. 2018), on float32 MLPs.
//
// One update on a minibatch of M transitions (s, a, r, s', discount):
//   critic:  y = r + discount * Q'(s', mu'(s'))      (discount 0 at a terminal s')
//            minimise L = 1/M sum w (y - Q(s, a))^2   (w = 1, or PER weights)
//   actor:   ascend 1/M sum Q(s, mu(s)), through the just-updated critic
//   targets: theta' <- tau theta + (1 - tau) theta'   (both networks)
// TD3 adds twin critics with y from min(Q1', Q2') at a smoothed target action
// clip(mu'(s') + clip(N(0, sigma~), -c, c), -1, 1), and updates the actor and
// all targets only every `td3_policy_delay` updates.
//
// With rate feedback (options.joint_rate_feedback) the policy is
// mu(s) = clamp(tanh(net(s)) - g .* s[rate index], -1, 1) on the raw
// observation s, everywhere above: the TD3 target, the actor step (the
// gradient passes the clamp straight through to the network's output) and
// act(); the action L2 term stays on the network's tanh output.
//
// With options.policy_average_tau = rho > 0 the policy that acts and is
// exported is an average of the actor: a <- a + rho (theta - a) after every
// actor step (a starts as theta); the updates above still use theta.
//
// Networks: actor s -> 400 relu -> 300 relu -> act tanh; critic [s, a] ->
// 400 relu -> 300 relu -> 1 linear (the action enters at the input, as the
// dissertation's Fig. 4.6; docs/learning.md says why).
//
// All buffers are allocated in the constructor: update() never allocates.
// With options.threads > 1 each update is split over a persistent thread
// team (batch columns for the passes, rows for the weight gradients, index
// ranges for Adam and the soft updates). Results are a pure function of the
// seed, the options (thread count included) and the data.
#pragma once

#include "freefloat/common/random.hpp"

#include <freefloat/learner/adam.hpp>
#include <freefloat/learner/mlp.hpp>
#include <freefloat/learner/normalizer.hpp>
#include <freefloat/learner/options.hpp>
#include <freefloat/learner/replay.hpp>
#include <freefloat/policy/network.hpp>

#include <memory>
#include <string>
#include <vector>

namespace freefloat::learner {

namespace detail {
class ThreadTeam;
}

struct UpdateStats {
  double critic_loss = 0.0;  // 1/M sum w (y - Q1)^2 before the step
  double mean_q = 0.0;       // mean Q1(s, a) before the step
  double actor_loss = 0.0;   // -mean Q1(s, mu(s)) before the actor step (0 if none)
  bool actor_updated = false;
};

// Everything an update depends on besides the replay, for checkpoints
// (training/checkpoint.hpp): restoring it into a Ddpg built with the same
// dims and options continues the run bit for bit (same samples, same noise).
struct AdamMoments {
  std::int64_t step = 0;
  std::vector<float> m, v;
};
struct DdpgState {
  std::int64_t updates = 0;
  std::vector<float> actor, actor_target;
  std::vector<float> actor_average;  // options.policy_average_tau > 0 only, else empty
  std::vector<std::vector<float>> critics, critic_targets;  // 1 (DDPG) or 2 (TD3)
  AdamMoments actor_adam;
  std::vector<AdamMoments> critic_adam;
  bool has_normalizer = false;
  double normalizer_count = 0.0;
  std::vector<double> normalizer_mean, normalizer_m2;
  // The two random streams (replay sampling, TD3 smoothing), as portable
  // generator words (common::RngState).
  common::RngState rng, noise_rng;
};

class Ddpg {
 public:
  // Throws std::invalid_argument for bad dimensions or options (naming them).
  // `rate_observation_index`: for options.joint_rate_feedback, the
  // observation element holding each action's joint rate (one per action;
  // required exactly when the feedback is on).
  Ddpg(int obs_dim, int act_dim, const LearnerOptions& options,
       std::vector<int> rate_observation_index = {});
  ~Ddpg();
  Ddpg(const Ddpg&) = delete;
  Ddpg& operator=(const Ddpg&) = delete;

  // One update on `batch` (batch.size() == options.batch_size). With
  // observation normalisation on, batch.obs and batch.next_obs are normalised
  // in place first. TD errors (y - Q1) are left in td_errors().
  UpdateStats update(Batch& batch);

  // Samples a minibatch from `replay` (the learner's own seeded stream),
  // updates, and feeds TD errors back as priorities when replay is
  // prioritised (beta annealed per options).
  UpdateStats update_from(ReplayBuffer& replay);

  // Deterministic action mu(s) in [-1, 1] for one raw observation (normalised
  // here when normalisation is on); with options.decision_interval > 1 the
  // decision alone, which the caller holds and damps by rate_feedback() on
  // every control step (policy::Controller). Not to be called concurrently
  // with update().
  void act(const float* obs, float* action);

  // Feeds observations into the running normaliser (no-op when it is off).
  void observe(const Eigen::Ref<const Eigen::MatrixXf>& observations);

  // Checkpoint support (see DdpgState). restore_state throws
  // std::invalid_argument naming the first part whose size differs from this
  // learner's (another config), leaving the learner unchanged.
  DdpgState save_state() const;
  void restore_state(const DdpgState& state);

  policy::NetworkWeights export_actor() const;
  policy::NormalizerState export_normalizer() const;  // empty (none) when off
  // The policy's rate feedback, for snapshots (empty when off).
  const policy::RateFeedback& rate_feedback() const { return exported_feedback_; }

  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  std::int64_t updates() const { return updates_; }
  const LearnerOptions& options() const { return options_; }
  const Mlp<float>& actor() const { return actor_; }
  const Mlp<float>& critic() const { return critic_; }
  int critic_count() const { return static_cast<int>(critic_params_.size()); }

  // Parameters (flat, layout of Mlp) and the last gradients, pre-clipping.
  std::vector<float>& actor_params() { return actor_params_; }
  std::vector<float>& actor_target_params() { return actor_target_; }
  // The acting/published policy's parameters: the average
  // (options.policy_average_tau > 0) or the trained actor itself.
  const std::vector<float>& policy_params() const {
    return actor_average_.empty() ? actor_params_ : actor_average_;
  }
  std::vector<float>& critic_params(int k = 0) {
    return critic_params_[static_cast<std::size_t>(k)];
  }
  std::vector<float>& critic_target_params(int k = 0) {
    return critic_target_[static_cast<std::size_t>(k)];
  }
  const std::vector<float>& actor_gradient() const { return actor_grad_; }
  const std::vector<float>& critic_gradient(int k = 0) const {
    return critic_grad_[static_cast<std::size_t>(k)];
  }
  const Eigen::VectorXf& targets() const { return y_; }     // y of the last update
  const Eigen::VectorXf& td_errors() const { return td_; }  // y - Q1 of the last update

 private:
  void run_update(Batch& batch, bool actor_step);
  void member_work(int member, Batch& batch, bool actor_step);
  // The phases of one update, each on one member's share (member_work).
  void critic_targets(const Batch& batch, int c0, int n);
  void critic_step(int member, const Batch& batch, int c0, int n);
  void actor_update(int member, const Batch& batch, int c0, int n);
  void soft_target_updates(int member);
  // The feedback term of column j: a_k <- clamp(a_k - g_k * rates(k, j), -1, 1).
  void apply_feedback(const Eigen::MatrixXf& rates, int j, float* a) const;

  int obs_dim_, act_dim_;
  LearnerOptions options_;
  Mlp<float> actor_;
  Mlp<float> critic_;
  std::vector<float> actor_params_, actor_target_, actor_grad_;
  std::vector<float> actor_average_;  // empty unless options.policy_average_tau > 0
  std::vector<std::vector<float>> critic_params_, critic_target_, critic_grad_;
  std::unique_ptr<Adam> actor_adam_;
  std::vector<std::unique_ptr<Adam>> critic_adam_;
  MlpWorkspace<float> actor_ws_;
  std::vector<MlpWorkspace<float>> critic_ws_;
  MlpWorkspace<float> act_ws_;  // batch of 1 for act()
  Eigen::VectorXf y_, td_, q_, q_pi_;
  Eigen::MatrixXf target_noise_;     // TD3 smoothing noise, drawn before the threads split
  std::vector<double> noise_scale_;  // options_.action_noise_scale resolved to act_dim_ entries
  // actor_output_step_scale per last-layer parameter (weights, then bias),
  // and those parameters before the Adam step; empty when every factor is 1.
  std::vector<float> output_step_scale_, output_before_step_;
  std::vector<double> sumsq_;      // per member and network, for clipping
  policy::RateFeedback feedback_;  // in the update and act(): empty when decisions are held
  policy::RateFeedback exported_feedback_;  // the policy's, whatever the decision interval
  Eigen::MatrixXf rates_,
      next_rates_;  // raw rates of s and s' (act_dim x batch), before normalising
  std::unique_ptr<RunningNormalizer> normalizer_;
  std::unique_ptr<detail::ThreadTeam> team_;
  common::Rng rng_;        // replay sampling
  common::Rng noise_rng_;  // TD3 target smoothing
  Batch batch_;            // for update_from()
  std::int64_t updates_ = 0;
};

}  // namespace freefloat::learner
