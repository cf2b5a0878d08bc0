#include "freefloat/learner/options.hpp"

#include "freefloat/policy/network.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::learner {

using common::Range;

namespace {

// A list of one factor in [0, 1] per action; empty when the key is absent.
std::vector<double> per_action_factors(const common::ConfigMap& m, const char* key) {
  if (!m.has(key)) return {};
  std::vector<double> factors = m.numbers(key);
  for (double v : factors) {
    if (!(v >= 0.0 && v <= 1.0))
      m.fail(key, "every factor must be in [0, 1] (one per action), got " + std::to_string(v));
  }
  if (factors.empty()) m.fail(key, "give one factor per action, or leave the key out");
  return factors;
}

}  // namespace

LearnerOptions load_learner_options(const common::ConfigMap& m) {
  LearnerOptions o;
  if (m.has("hidden")) {
    o.hidden.clear();
    for (double v : m.numbers("hidden")) {
      if (v < 1 || v > 65536 || v != static_cast<double>(static_cast<int>(v))) {
        m.fail("hidden",
               "every hidden width must be an integer in [1, 65536], got " + std::to_string(v));
      }
      o.hidden.push_back(static_cast<int>(v));
    }
    if (o.hidden.empty()) m.fail("hidden", "needs at least one hidden layer, e.g. [400, 300]");
  }
  o.algorithm =
      m.choice("algorithm", "ddpg", {"ddpg", "td3"}) == "td3" ? Algorithm::kTd3 : Algorithm::kDdpg;
  o.gamma = m.number("gamma", o.gamma, {0.0, 1.0});
  o.tau = m.number("tau", o.tau, {0.0, 1.0});
  o.actor_lr = m.number("actor_lr", o.actor_lr, {0.0, 1.0});
  o.critic_lr = m.number("critic_lr", o.critic_lr, {0.0, 1.0});
  o.adam_beta1 = m.number("adam_beta1", o.adam_beta1, {0.0, 0.999999});
  o.adam_beta2 = m.number("adam_beta2", o.adam_beta2, {0.0, 0.999999});
  o.adam_epsilon = m.number("adam_epsilon", o.adam_epsilon, Range::positive());
  o.grad_clip_norm = m.number("grad_clip_norm", o.grad_clip_norm, Range::at_least(0.0));
  o.actor_action_l2 = m.number("actor_action_l2", o.actor_action_l2, Range::at_least(0.0));
  o.policy_average_tau = m.number("policy_average_tau", o.policy_average_tau, {0.0, 1.0});
  o.final_layer_init = m.number("final_layer_init", o.final_layer_init, Range::positive());
  o.batch_size = static_cast<int>(m.integer("batch_size", o.batch_size, {1, 65536}));
  o.replay_capacity = m.integer("replay_capacity", o.replay_capacity, {1, 2147483648.0});
  o.prioritized_replay = m.boolean("prioritized_replay", o.prioritized_replay);
  o.per_alpha = m.number("per_alpha", o.per_alpha, {0.0, 1.0});
  o.per_beta_start = m.number("per_beta_start", o.per_beta_start, {0.0, 1.0});
  o.per_beta_updates = m.integer("per_beta_updates", o.per_beta_updates, Range::at_least(1));
  o.per_epsilon = m.number("per_epsilon", o.per_epsilon, Range::positive());
  o.n_step = static_cast<int>(m.integer("n_step", o.n_step, {1, 1000}));
  o.td3_policy_delay =
      static_cast<int>(m.integer("td3_policy_delay", o.td3_policy_delay, {1, 1000}));
  o.td3_target_noise = m.number("td3_target_noise", o.td3_target_noise, Range::at_least(0.0));
  o.td3_noise_clip = m.number("td3_noise_clip", o.td3_noise_clip, Range::at_least(0.0));
  o.noise = m.choice("noise", "gaussian", {"gaussian", "ou"}) == "ou"
                ? NoiseKind::kOrnsteinUhlenbeck
                : NoiseKind::kGaussian;
  o.noise_sigma = m.number("noise_sigma", o.noise_sigma, Range::at_least(0.0));
  o.ou_theta = m.number("ou_theta", o.ou_theta, Range::at_least(0.0));
  o.ou_dt = m.number("ou_dt", o.ou_dt, Range::positive());
  o.action_noise_scale = per_action_factors(m, "action_noise_scale");
  o.actor_output_step_scale = per_action_factors(m, "actor_output_step_scale");
  if (m.has("joint_rate_feedback")) {
    o.joint_rate_feedback = m.numbers("joint_rate_feedback");
    if (o.joint_rate_feedback.empty())
      m.fail("joint_rate_feedback", "give one gain per action, or leave the key out");
    for (double g : o.joint_rate_feedback) {
      if (!(g >= 0.0) || !std::isfinite(g))
        m.fail("joint_rate_feedback",
               "every gain must be finite and >= 0 (action units per rad/s), got " +
                   std::to_string(g));
    }
  }
  o.decision_interval = static_cast<int>(
      m.integer("decision_interval", o.decision_interval, {1, policy::kMaxDecisionInterval}));
  o.normalize_observations = m.boolean("normalize_observations", o.normalize_observations);
  o.observation_clip = m.number("observation_clip", o.observation_clip, Range::positive());
  o.normalizer_window = m.number("normalizer_window", o.normalizer_window, Range::at_least(0.0));
  if (o.normalizer_window > 0 && o.normalizer_window < 2)
    m.fail("normalizer_window", "must be 0 (off) or at least 2 samples");
  o.threads = static_cast<int>(m.integer("threads", o.threads, {1, 64}));
  o.seed = static_cast<std::uint64_t>(m.integer("seed", 0, {0, 9.0e18}));
  m.finish();
  return o;
}

std::vector<double> resolve_per_action(const std::vector<double>& factors, std::string_view name,
                                       int act_dim) {
  if (factors.empty())
    return std::vector<double>(static_cast<std::size_t>(std::max(act_dim, 0)), 1.0);
  if (static_cast<int>(factors.size()) != act_dim) {
    throw std::invalid_argument("learner." + std::string(name) + " has " +
                                std::to_string(factors.size()) + " factors but the action has " +
                                std::to_string(act_dim) +
                                " entries (one factor per joint, in joint order)");
  }
  return factors;
}

void validate(const LearnerOptions& o) {
  auto bad = [](const std::string& field, double v, const std::string& allowed) {
    throw std::invalid_argument("LearnerOptions." + field + " = " + std::to_string(v) +
                                " is out of range; allowed: " + allowed);
  };
  if (o.hidden.empty())
    throw std::invalid_argument("LearnerOptions.hidden is empty; e.g. {400, 300}");
  for (int h : o.hidden)
    if (h < 1) bad("hidden[i]", h, ">= 1");
  if (!(o.gamma >= 0 && o.gamma <= 1)) bad("gamma", o.gamma, "[0, 1]");
  if (!(o.tau >= 0 && o.tau <= 1)) bad("tau", o.tau, "[0, 1]");
  if (!(o.actor_lr >= 0)) bad("actor_lr", o.actor_lr, ">= 0");
  if (!(o.critic_lr >= 0)) bad("critic_lr", o.critic_lr, ">= 0");
  if (!(o.grad_clip_norm >= 0)) bad("grad_clip_norm", o.grad_clip_norm, ">= 0 (0 = off)");
  if (!(o.actor_action_l2 >= 0) || !std::isfinite(o.actor_action_l2))
    bad("actor_action_l2", o.actor_action_l2, ">= 0 (0 = off)");
  if (!(o.policy_average_tau >= 0 && o.policy_average_tau <= 1))
    bad("policy_average_tau", o.policy_average_tau, "[0, 1] (0 = off)");
  if (o.batch_size < 1) bad("batch_size", o.batch_size, ">= 1");
  if (o.replay_capacity < 1) bad("replay_capacity", double(o.replay_capacity), ">= 1");
  if (o.n_step < 1) bad("n_step", o.n_step, ">= 1");
  const auto check_factors = [&bad](const char* name, const std::vector<double>& factors) {
    for (double v : factors)
      if (!(v >= 0.0 && v <= 1.0)) bad(std::string(name) + "[i]", v, "[0, 1]");
  };
  check_factors("action_noise_scale", o.action_noise_scale);
  check_factors("actor_output_step_scale", o.actor_output_step_scale);
  for (double g : o.joint_rate_feedback)
    if (!(g >= 0.0) || !std::isfinite(g)) bad("joint_rate_feedback[i]", g, "finite, >= 0");
  if (o.decision_interval < 1 || o.decision_interval > policy::kMaxDecisionInterval)
    bad("decision_interval", o.decision_interval,
        "1 to " + std::to_string(policy::kMaxDecisionInterval) + " control steps");
  if (!(o.normalizer_window == 0 || o.normalizer_window >= 2))
    bad("normalizer_window", o.normalizer_window, "0 (off) or >= 2");
  if (o.td3_policy_delay < 1) bad("td3_policy_delay", o.td3_policy_delay, ">= 1");
  if (o.threads < 1 || o.threads > 64) bad("threads", o.threads, "[1, 64]");
  if (o.batch_size < o.threads) bad("batch_size", o.batch_size, ">= threads");
}

}  // namespace freefloat::learner
