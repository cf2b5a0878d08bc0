#include "freefloat/learner/ddpg.hpp"

#include "freefloat/learner/backend.hpp"
#include "thread_team.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace freefloat::learner {

namespace {

AdamOptions adam_options(const LearnerOptions& o, double lr) {
  AdamOptions a;
  a.learning_rate = lr;
  a.beta1 = o.adam_beta1;
  a.beta2 = o.adam_beta2;
  a.epsilon = o.adam_epsilon;
  return a;
}

int checked_dim(int d, const char* what) {
  if (d < 1 || d > 1 << 20) {
    throw std::invalid_argument(std::string("Ddpg: ") + what + " must be in [1, 2^20], got " +
                                std::to_string(d));
  }
  return d;
}

// [begin, end) of part `m` of `n` equal pieces of [0, total).
inline std::int64_t split(std::int64_t total, int m, int n) { return total * m / n; }

}  // namespace

Ddpg::Ddpg(int obs_dim, int act_dim, const LearnerOptions& options,
           std::vector<int> rate_observation_index)
    : obs_dim_(checked_dim(obs_dim, "obs_dim")),
      act_dim_(checked_dim(act_dim, "act_dim")),
      options_((validate(options), options)),
      actor_(obs_dim, options.hidden, act_dim, Activation::kRelu, Activation::kTanh),
      critic_(obs_dim + act_dim, options.hidden, 1, Activation::kRelu, Activation::kIdentity),
      actor_ws_(actor_.make_workspace(options.batch_size)),
      act_ws_(actor_.make_workspace(1)),
      rng_(common::derive_seed(options.seed, 1)),
      noise_rng_(common::derive_seed(options.seed, 2)),
      batch_(obs_dim, act_dim, options.batch_size) {
  const int critics = options_.algorithm == Algorithm::kTd3 ? 2 : 1;
  const int b = options_.batch_size;
  noise_scale_ = resolve_per_action(options_.action_noise_scale, "action_noise_scale", act_dim);
  if (!options_.joint_rate_feedback.empty()) {
    if (static_cast<int>(options_.joint_rate_feedback.size()) != act_dim) {
      throw std::invalid_argument("learner.joint_rate_feedback has " +
                                  std::to_string(options_.joint_rate_feedback.size()) +
                                  " gains but the action has " + std::to_string(act_dim) +
                                  " entries (one gain per joint, in joint order)");
    }
    if (static_cast<int>(rate_observation_index.size()) != act_dim) {
      throw std::invalid_argument(
          "Ddpg: joint_rate_feedback needs one observation index per "
          "action (got " +
          std::to_string(rate_observation_index.size()) + ")");
    }
    for (const int index : rate_observation_index) {
      if (index < 0 || index >= obs_dim) {
        throw std::invalid_argument("Ddpg: rate feedback observation index " +
                                    std::to_string(index) + " is outside the observation (" +
                                    std::to_string(obs_dim) + " elements)");
      }
    }
    feedback_.observation_index = std::move(rate_observation_index);
    feedback_.gain = Eigen::Map<const Eigen::VectorXd>(options_.joint_rate_feedback.data(), act_dim)
                         .cast<float>();
    rates_.setZero(act_dim, b);
    next_rates_.setZero(act_dim, b);
    exported_feedback_ = feedback_;
    // With decisions held over K > 1 control steps the feedback acts inside
    // the hold, on rates the decision's observation does not show: it is
    // part of the environment there, and the critic judges the decision.
    if (options_.decision_interval > 1) feedback_ = {};
  } else if (!rate_observation_index.empty()) {
    throw std::invalid_argument(
        "Ddpg: rate feedback observation indices given but learner.joint_rate_feedback is off");
  }
  const std::vector<double> step_scale =
      resolve_per_action(options_.actor_output_step_scale, "actor_output_step_scale", act_dim);
  if (std::any_of(step_scale.begin(), step_scale.end(), [](double g) { return g != 1.0; })) {
    const auto& last = actor_.layers().back();  // weights column-major (out x in), then bias
    for (int k = 0; k < last.in; ++k)
      for (int j = 0; j < last.out; ++j)
        output_step_scale_.push_back(static_cast<float>(step_scale[static_cast<std::size_t>(j)]));
    for (int j = 0; j < last.out; ++j)
      output_step_scale_.push_back(static_cast<float>(step_scale[static_cast<std::size_t>(j)]));
    output_before_step_.assign(output_step_scale_.size(), 0.0f);
  }
  common::Rng init(common::derive_seed(options_.seed, 0));
  actor_params_.assign(static_cast<std::size_t>(actor_.param_count()), 0.0f);
  actor_.init_lillicrap(actor_params_.data(), init, options_.final_layer_init);
  // As if the last layer were g_j * V with V initialised and stepped as
  // usual: the initial output of action j is g_j times smaller too, else a
  // slow-learning output would keep its random initial bias.
  const std::size_t last0 = actor_params_.size() - output_step_scale_.size();
  for (std::size_t i = 0; i < output_step_scale_.size(); ++i)
    actor_params_[last0 + i] *= output_step_scale_[i];
  actor_target_ = actor_params_;  // Table 4.1: targets start as copies
  if (options_.policy_average_tau > 0) actor_average_ = actor_params_;
  actor_grad_.assign(actor_params_.size(), 0.0f);
  actor_adam_ =
      std::make_unique<Adam>(actor_.param_count(), adam_options(options_, options_.actor_lr));
  for (int k = 0; k < critics; ++k) {
    std::vector<float> p(static_cast<std::size_t>(critic_.param_count()), 0.0f);
    critic_.init_lillicrap(p.data(), init, options_.final_layer_init);
    critic_params_.push_back(p);
    critic_target_.push_back(p);
    critic_grad_.emplace_back(p.size(), 0.0f);
    critic_adam_.push_back(
        std::make_unique<Adam>(critic_.param_count(), adam_options(options_, options_.critic_lr)));
    critic_ws_.push_back(critic_.make_workspace(b));
  }
  y_.setZero(b);
  td_.setZero(b);
  q_.setZero(b);
  q_pi_.setZero(b);
  target_noise_.setZero(act_dim, b);
  sumsq_.assign(static_cast<std::size_t>((critics + 1) * options_.threads), 0.0);
  if (options_.normalize_observations) {
    normalizer_ = std::make_unique<RunningNormalizer>(obs_dim, options_.observation_clip, 1e-4,
                                                      options_.normalizer_window);
  }
  use_single_threaded_blas();
  team_ = std::make_unique<detail::ThreadTeam>(options_.threads);
}

Ddpg::~Ddpg() = default;

UpdateStats Ddpg::update(Batch& batch) {
  const int b = options_.batch_size;
  if (batch.size() != b || batch.obs.rows() != obs_dim_ || batch.action.rows() != act_dim_) {
    throw std::invalid_argument("Ddpg::update: batch is " + std::to_string(batch.obs.rows()) + "x" +
                                std::to_string(batch.size()) + " obs, " +
                                std::to_string(batch.action.rows()) + " actions; expected " +
                                std::to_string(obs_dim_) + "x" + std::to_string(b) + ", " +
                                std::to_string(act_dim_));
  }
  if (!feedback_.empty()) {  // the raw rates, before normalising
    for (int k = 0; k < act_dim_; ++k) {
      const auto index =
          static_cast<Eigen::Index>(feedback_.observation_index[static_cast<std::size_t>(k)]);
      rates_.row(k) = batch.obs.row(index);
      next_rates_.row(k) = batch.next_obs.row(index);
    }
  }
  if (normalizer_) {
    normalizer_->normalize(batch.obs);
    normalizer_->normalize(batch.next_obs);
  }
  const bool td3 = options_.algorithm == Algorithm::kTd3;
  const bool actor_step = !td3 || (updates_ + 1) % options_.td3_policy_delay == 0;
  if (td3) {
    // Drawn here, in one fixed order, so results do not depend on the thread split.
    const double sd = options_.td3_target_noise, c = options_.td3_noise_clip;
    for (int j = 0; j < b; ++j) {
      for (int i = 0; i < act_dim_; ++i) {
        const double scale = noise_scale_[static_cast<std::size_t>(i)];
        target_noise_(i, j) =
            static_cast<float>(scale * std::clamp(sd * noise_rng_.normal(), -c, c));
      }
    }
  }
  for (auto& a : critic_adam_) a->begin_step();
  if (actor_step) actor_adam_->begin_step();
  run_update(batch, actor_step);
  ++updates_;

  UpdateStats s;
  double loss = 0.0, mq = 0.0, api = 0.0;
  for (int j = 0; j < b; ++j) {
    loss += double(batch.weight[j]) * double(td_[j]) * double(td_[j]);
    mq += q_[j];
    api += q_pi_[j];
  }
  s.critic_loss = loss / b;
  s.mean_q = mq / b;
  s.actor_updated = actor_step;
  s.actor_loss = actor_step ? -api / b : 0.0;
  return s;
}

namespace {

void check_size(std::size_t got, std::size_t want, const std::string& what) {
  if (got != want) {
    throw std::invalid_argument("learner state does not fit this learner: " + what + " has " +
                                std::to_string(got) + " values, expected " + std::to_string(want) +
                                " (a checkpoint of another config?)");
  }
}

}  // namespace

DdpgState Ddpg::save_state() const {
  DdpgState s;
  s.updates = updates_;
  s.actor = actor_params_;
  s.actor_target = actor_target_;
  s.actor_average = actor_average_;
  s.critics = critic_params_;
  s.critic_targets = critic_target_;
  s.actor_adam = {actor_adam_->step(), actor_adam_->first_moment(), actor_adam_->second_moment()};
  for (const auto& a : critic_adam_)
    s.critic_adam.push_back({a->step(), a->first_moment(), a->second_moment()});
  if (normalizer_) {
    s.has_normalizer = true;
    s.normalizer_count = normalizer_->count();
    s.normalizer_mean.assign(normalizer_->mean().data(),
                             normalizer_->mean().data() + normalizer_->mean().size());
    s.normalizer_m2.assign(normalizer_->m2().data(),
                           normalizer_->m2().data() + normalizer_->m2().size());
  }
  s.rng = rng_.state();
  s.noise_rng = noise_rng_.state();
  return s;
}

void Ddpg::restore_state(const DdpgState& s) {
  // Every check first, so a refused state leaves the learner as it was.
  if (s.updates < 0) throw std::invalid_argument("learner state: negative update count");
  check_size(s.actor.size(), actor_params_.size(), "actor");
  check_size(s.actor_target.size(), actor_target_.size(), "actor target");
  // A state saved without averaging restores into an averaging learner with
  // the average at the actor (as a fresh one starts); the reverse drops it.
  if (!actor_average_.empty() && !s.actor_average.empty())
    check_size(s.actor_average.size(), actor_average_.size(), "actor average");
  check_size(s.critics.size(), critic_params_.size(), "critic count");
  check_size(s.critic_targets.size(), critic_target_.size(), "critic target count");
  check_size(s.critic_adam.size(), critic_adam_.size(), "critic optimiser count");
  for (std::size_t k = 0; k < critic_params_.size(); ++k) {
    check_size(s.critics[k].size(), critic_params_[k].size(), "critic " + std::to_string(k));
    check_size(s.critic_targets[k].size(), critic_target_[k].size(),
               "critic target " + std::to_string(k));
    check_size(s.critic_adam[k].m.size(), critic_params_[k].size(), "critic optimiser m");
    check_size(s.critic_adam[k].v.size(), critic_params_[k].size(), "critic optimiser v");
  }
  check_size(s.actor_adam.m.size(), actor_params_.size(), "actor optimiser m");
  check_size(s.actor_adam.v.size(), actor_params_.size(), "actor optimiser v");
  if (s.has_normalizer != (normalizer_ != nullptr)) {
    throw std::invalid_argument(
        std::string("learner state ") + (s.has_normalizer ? "has" : "lacks") +
        " an observation normaliser but normalize_observations is " + (normalizer_ ? "on" : "off"));
  }
  // Validated before anything changes (set_state refuses a bad state).
  common::Rng restored_rng, restored_noise_rng;
  restored_rng.set_state(s.rng);
  restored_noise_rng.set_state(s.noise_rng);
  if (normalizer_) {
    const auto n = static_cast<std::size_t>(obs_dim_);
    check_size(s.normalizer_mean.size(), n, "normaliser mean");
    check_size(s.normalizer_m2.size(), n, "normaliser M2");
    normalizer_->restore(s.normalizer_count,
                         Eigen::Map<const Eigen::VectorXd>(s.normalizer_mean.data(), obs_dim_),
                         Eigen::Map<const Eigen::VectorXd>(s.normalizer_m2.data(), obs_dim_));
  }
  actor_adam_->restore(s.actor_adam.step, s.actor_adam.m, s.actor_adam.v);
  for (std::size_t k = 0; k < critic_adam_.size(); ++k)
    critic_adam_[k]->restore(s.critic_adam[k].step, s.critic_adam[k].m, s.critic_adam[k].v);
  actor_params_ = s.actor;
  actor_target_ = s.actor_target;
  if (!actor_average_.empty()) actor_average_ = s.actor_average.empty() ? s.actor : s.actor_average;
  critic_params_ = s.critics;
  critic_target_ = s.critic_targets;
  rng_ = restored_rng;
  noise_rng_ = restored_noise_rng;
  updates_ = s.updates;
}

UpdateStats Ddpg::update_from(ReplayBuffer& replay) {
  if (replay.obs_dim() != obs_dim_ || replay.act_dim() != act_dim_) {
    throw std::invalid_argument("Ddpg::update_from: replay holds obs " +
                                std::to_string(replay.obs_dim()) + ", actions " +
                                std::to_string(replay.act_dim()) + "; learner expects " +
                                std::to_string(obs_dim_) + ", " + std::to_string(act_dim_));
  }
  if (replay.options().prioritized) {
    const double f = std::min(1.0, double(updates_) / double(options_.per_beta_updates));
    replay.set_beta(options_.per_beta_start + (1.0 - options_.per_beta_start) * f);
  }
  replay.sample(rng_, batch_);
  UpdateStats s = update(batch_);
  if (replay.options().prioritized) replay.update_priorities(batch_.index, td_.data(), td_.size());
  return s;
}

void Ddpg::run_update(Batch& batch, bool actor_step) {
  auto work = [this, &batch, actor_step](int member) { member_work(member, batch, actor_step); };
  team_->run(work);
}

void Ddpg::member_work(int m, Batch& batch, bool actor_step) {
  const int T = options_.threads;
  const int B = options_.batch_size;
  const int c0 = static_cast<int>(split(B, m, T));
  const int n = static_cast<int>(split(B, m + 1, T)) - c0;
  // Each member owns batch columns [c0, c0 + n) and a slice of every
  // parameter array; the barriers order the phases that read another
  // member's results.
  critic_targets(batch, c0, n);
  critic_step(m, batch, c0, n);
  if (!actor_step) return;
  team_->barrier();  // the actor step reads the updated critic
  actor_update(m, batch, c0, n);
  soft_target_updates(m);
}

// y = r + discount * min_k Q'_k(s', mu'(s')) (TD3: mu' smoothed and clipped).
void Ddpg::critic_targets(const Batch& batch, int c0, int n) {
  const int K = critic_count();
  const int od = obs_dim_, ad = act_dim_;
  std::memcpy(actor_ws_.input().col(c0).data(), batch.next_obs.col(c0).data(),
              sizeof(float) * od * n);
  actor_.forward(actor_target_.data(), actor_ws_, c0, n);
  const bool td3 = options_.algorithm == Algorithm::kTd3;
  for (int k = 0; k < K; ++k) {
    auto& in = critic_ws_[static_cast<std::size_t>(k)].input();
    for (int j = c0; j < c0 + n; ++j) {
      std::memcpy(in.col(j).data(), batch.next_obs.col(j).data(), sizeof(float) * od);
      float* a = in.col(j).data() + od;
      std::memcpy(a, actor_ws_.output().col(j).data(), sizeof(float) * ad);
      apply_feedback(next_rates_, j, a);
      if (td3) {
        for (int i = 0; i < ad; ++i) a[i] = std::clamp(a[i] + target_noise_(i, j), -1.0f, 1.0f);
      }
    }
    critic_.forward(critic_target_[static_cast<std::size_t>(k)].data(),
                    critic_ws_[static_cast<std::size_t>(k)], c0, n);
  }
  for (int j = c0; j < c0 + n; ++j) {
    float qn = critic_ws_[0].output()(0, j);
    for (int k = 1; k < K; ++k)
      qn = std::min(qn, critic_ws_[static_cast<std::size_t>(k)].output()(0, j));
    y_[j] = batch.reward[j] + batch.discount[j] * qn;  // discount 0: terminal, y = r
  }
}

// One gradient step of every online critic on (s, a), loss 1/B sum w (y - Q)^2.
void Ddpg::critic_step(int m, const Batch& batch, int c0, int n) {
  const int T = options_.threads;
  const int B = options_.batch_size;
  const int K = critic_count();
  const int od = obs_dim_, ad = act_dim_;
  const float scale = 2.0f / static_cast<float>(B);
  for (int k = 0; k < K; ++k) {
    MlpWorkspace<float>& ws = critic_ws_[static_cast<std::size_t>(k)];
    auto& in = ws.input();
    for (int j = c0; j < c0 + n; ++j) {
      std::memcpy(in.col(j).data(), batch.obs.col(j).data(), sizeof(float) * od);
      std::memcpy(in.col(j).data() + od, batch.action.col(j).data(), sizeof(float) * ad);
    }
    critic_.forward(critic_params_[static_cast<std::size_t>(k)].data(), ws, c0, n);
    for (int j = c0; j < c0 + n; ++j) {
      const float q = ws.output()(0, j);
      if (k == 0) {
        q_[j] = q;
        td_[j] = y_[j] - q;
      }
      ws.output_grad()(0, j) = scale * batch.weight[j] * (q - y_[j]);
    }
    critic_.backward(critic_params_[static_cast<std::size_t>(k)].data(), ws, c0, n, false);
  }
  team_->barrier();
  for (int k = 0; k < K; ++k) {
    sumsq_[static_cast<std::size_t>(k * T + m)] = critic_.weight_gradients(
        critic_ws_[static_cast<std::size_t>(k)], B,
        critic_grad_[static_cast<std::size_t>(k)].data(), m, T, options_.grad_clip_norm > 0);
  }
  team_->barrier();
  for (int k = 0; k < K; ++k) {
    double ss = 0.0;
    for (int t = 0; t < T; ++t) ss += sumsq_[static_cast<std::size_t>(k * T + t)];
    const float f = static_cast<float>(clip_factor(ss, options_.grad_clip_norm));
    const std::int64_t P = critic_.param_count();
    critic_adam_[static_cast<std::size_t>(k)]->apply(
        critic_params_[static_cast<std::size_t>(k)].data(),
        critic_grad_[static_cast<std::size_t>(k)].data(), split(P, m, T), split(P, m + 1, T), f);
  }
}

// One gradient step of the actor ascending Q1(s, mu(s)).
void Ddpg::actor_update(int m, const Batch& batch, int c0, int n) {
  const int T = options_.threads;
  const int B = options_.batch_size;
  const int K = critic_count();
  const int od = obs_dim_, ad = act_dim_;
  std::memcpy(actor_ws_.input().col(c0).data(), batch.obs.col(c0).data(), sizeof(float) * od * n);
  actor_.forward(actor_params_.data(), actor_ws_, c0, n);
  MlpWorkspace<float>& cw = critic_ws_[0];
  for (int j = c0; j < c0 + n; ++j) {  // rows [0, od) still hold s from the critic step
    float* a = cw.input().col(j).data() + od;
    std::memcpy(a, actor_ws_.output().col(j).data(), sizeof(float) * ad);
    // The feedback term has no parameters: dQ/da reaches the network's
    // output unchanged where the clamp is inactive, and not at all where it
    // is active (below), as the chain rule says.
    apply_feedback(rates_, j, a);
  }
  critic_.forward(critic_params_[0].data(), cw, c0, n);
  const float inv_b = -1.0f / static_cast<float>(B);
  for (int j = c0; j < c0 + n; ++j) {
    q_pi_[j] = cw.output()(0, j);
    cw.output_grad()(0, j) = inv_b;
  }
  critic_.backward(critic_params_[0].data(), cw, c0, n, true);  // dQ/d[s, a]; no critic grads
  // d/da of actor_action_l2 * (1/B) sum_j (1/ad) sum_k a_jk^2.
  const float l2_scale = static_cast<float>(2.0 * options_.actor_action_l2) /
                         (static_cast<float>(B) * static_cast<float>(ad));
  for (int j = c0; j < c0 + n; ++j) {
    std::memcpy(actor_ws_.output_grad().col(j).data(), cw.input_grad().col(j).data() + od,
                sizeof(float) * ad);
    // A saturated clamp makes the critic's action independent of the
    // network's output: passing dQ/da straight through would keep pushing
    // that output further into saturation, changing nothing the critic sees.
    if (!feedback_.empty()) {
      for (int k = 0; k < ad; ++k) {
        const float unclamped = actor_ws_.output()(k, j) - feedback_.gain(k) * rates_(k, j);
        if (unclamped > 1.0f || unclamped < -1.0f) actor_ws_.output_grad()(k, j) = 0.0f;
      }
    }
    if (l2_scale != 0.0f) actor_ws_.output_grad().col(j) += l2_scale * actor_ws_.output().col(j);
  }
  actor_.backward(actor_params_.data(), actor_ws_, c0, n, false);
  team_->barrier();
  sumsq_[static_cast<std::size_t>(K * T + m)] =
      actor_.weight_gradients(actor_ws_, B, actor_grad_.data(), m, T, options_.grad_clip_norm > 0);
  team_->barrier();
  double ss = 0.0;
  for (int t = 0; t < T; ++t) ss += sumsq_[static_cast<std::size_t>(K * T + t)];
  const float f = static_cast<float>(clip_factor(ss, options_.grad_clip_norm));
  const std::int64_t PA = actor_.param_count();
  // The last layer is the tail of the flat array (weights, then bias).
  const std::int64_t last0 = PA - static_cast<std::int64_t>(output_step_scale_.size());
  if (!output_step_scale_.empty()) {
    if (m == 0) {
      std::copy(actor_params_.begin() + last0, actor_params_.end(), output_before_step_.begin());
    }
    team_->barrier();  // nobody steps the last layer before it is saved
  }
  actor_adam_->apply(actor_params_.data(), actor_grad_.data(), split(PA, m, T), split(PA, m + 1, T),
                     f);
  if (!output_step_scale_.empty()) {
    team_->barrier();  // every member's Adam step is done
    if (m == 0) {
      // p = p_before + g * (p_adam - p_before): Adam's step, g times shorter.
      for (std::size_t i = 0; i < output_step_scale_.size(); ++i) {
        float& p = actor_params_[static_cast<std::size_t>(last0) + i];
        p = output_before_step_[i] + output_step_scale_[i] * (p - output_before_step_[i]);
      }
    }
    team_->barrier();  // the target update below reads the scaled parameters
  }
}

// DDPG: every update; TD3: with the delayed actor step.
void Ddpg::soft_target_updates(int m) {
  const int T = options_.threads;
  const int K = critic_count();
  const std::int64_t PA = actor_.param_count();
  const float tau = static_cast<float>(options_.tau);
  soft_update(actor_target_.data(), actor_params_.data(), split(PA, m, T), split(PA, m + 1, T),
              tau);
  if (!actor_average_.empty()) {
    soft_update(actor_average_.data(), actor_params_.data(), split(PA, m, T), split(PA, m + 1, T),
                static_cast<float>(options_.policy_average_tau));
  }
  const std::int64_t PC = critic_.param_count();
  for (int k = 0; k < K; ++k) {
    soft_update(critic_target_[static_cast<std::size_t>(k)].data(),
                critic_params_[static_cast<std::size_t>(k)].data(), split(PC, m, T),
                split(PC, m + 1, T), tau);
  }
}

namespace {

// a_k <- clamp(a_k - g_k * rate(k), -1, 1): the one definition of the
// feedback term for the update (minibatch rates) and act() (raw obs).
template <typename RateOf>
void damp(const policy::RateFeedback& feedback, float* a, RateOf rate) {
  for (Eigen::Index k = 0; k < feedback.gain.size(); ++k)
    a[k] = std::clamp(a[k] - feedback.gain(k) * rate(k), -1.0f, 1.0f);
}

}  // namespace

void Ddpg::apply_feedback(const Eigen::MatrixXf& rates, int j, float* a) const {
  damp(feedback_, a, [&](Eigen::Index k) { return rates(k, j); });
}

void Ddpg::act(const float* obs, float* action) {
  std::memcpy(act_ws_.input().data(), obs, sizeof(float) * obs_dim_);
  if (normalizer_) normalizer_->normalize(act_ws_.input().leftCols(1));
  actor_.forward(policy_params().data(), act_ws_, 0, 1);
  std::memcpy(action, act_ws_.output().data(), sizeof(float) * act_dim_);
  damp(feedback_, action, [&](Eigen::Index k) {
    return obs[feedback_.observation_index[static_cast<std::size_t>(k)]];
  });
}

void Ddpg::observe(const Eigen::Ref<const Eigen::MatrixXf>& observations) {
  if (normalizer_) normalizer_->update(observations);
}

policy::NetworkWeights Ddpg::export_actor() const {
  return actor_.export_weights(policy_params().data());
}

policy::NormalizerState Ddpg::export_normalizer() const {
  if (normalizer_) return normalizer_->export_state();
  // Empty, i.e. none: an identity state would still clamp the inputs to
  // +-clip in policy::Policy, which this learner's actor never saw.
  return {};
}

}  // namespace freefloat::learner
