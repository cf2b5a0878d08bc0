// DDPG/TD3 updates: targets, gradients against a double-precision reference,
// determinism, option loading and a small learning problem.
#include <freefloat/common/config.hpp>
#include <freefloat/common/random.hpp>
#include <freefloat/learner/ddpg.hpp>
#include <freefloat/learner/options.hpp>
#include <freefloat/learner/replay.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace freefloat::learner {
namespace {

constexpr int kObs = 5, kAct = 2, kBatch = 16;

LearnerOptions small_options() {
  LearnerOptions o;
  o.hidden = {24, 16};
  o.batch_size = kBatch;
  o.seed = 123;
  return o;
}

Batch random_batch(std::uint64_t seed) {
  common::Rng rng(seed);
  Batch b(kObs, kAct, kBatch);
  for (int j = 0; j < kBatch; ++j) {
    for (int i = 0; i < kObs; ++i) {
      b.obs(i, j) = float(rng.uniform(-1, 1));
      b.next_obs(i, j) = float(rng.uniform(-1, 1));
    }
    for (int i = 0; i < kAct; ++i) b.action(i, j) = float(rng.uniform(-1, 1));
    b.reward[j] = float(rng.normal());
    b.discount[j] =
        j % 4 == 0 ? 0.0f : 0.99f;  // every 4th terminal; others non-terminal or truncated
    b.weight[j] = 1.0f;
  }
  return b;
}

std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// Double-precision reference of one network's output on a batch.
Eigen::MatrixXd forward_ref(const Mlp<double>& net, const std::vector<double>& p,
                            const Eigen::MatrixXd& x) {
  MlpWorkspace<double> ws = net.make_workspace(static_cast<int>(x.cols()));
  ws.input() = x;
  net.forward(p.data(), ws, 0, static_cast<int>(x.cols()));
  return ws.output();
}

struct Nets {
  Mlp<double> actor{kObs, {24, 16}, kAct, Activation::kRelu, Activation::kTanh};
  Mlp<double> critic{kObs + kAct, {24, 16}, 1, Activation::kRelu, Activation::kIdentity};
};

Eigen::MatrixXd stack(const Eigen::MatrixXd& s, const Eigen::MatrixXd& a) {
  Eigen::MatrixXd x(s.rows() + a.rows(), s.cols());
  x << s, a;
  return x;
}

// The actor gradient of J = -1/B sum Q(s, to_action(mu(s))) in double, by
// the chain rule: to_action is element-wise, and passes(mu) is its derivative
// d to_action / d mu (identity: all ones; the rate feedback's clamp: 0 where
// it saturates, 1 elsewhere).
template <typename ToAction, typename Passes>
std::vector<double> reference_actor_gradient(const Nets& n, const std::vector<double>& pa,
                                             const std::vector<double>& pc,
                                             const Eigen::MatrixXd& s, ToAction to_action,
                                             Passes passes) {
  const int cols = static_cast<int>(s.cols());
  MlpWorkspace<double> aw = n.actor.make_workspace(cols);
  aw.input() = s;
  n.actor.forward(pa.data(), aw, 0, cols);
  MlpWorkspace<double> cw = n.critic.make_workspace(cols);
  cw.input() = stack(s, to_action(aw.output()));
  n.critic.forward(pc.data(), cw, 0, cols);
  cw.output_grad().setConstant(-1.0 / cols);
  n.critic.backward(pc.data(), cw, 0, cols, true);
  aw.output_grad() = cw.input_grad().bottomRows(kAct).cwiseProduct(passes(aw.output()));
  n.actor.backward(pa.data(), aw, 0, cols, false);
  std::vector<double> ga(pa.size());
  n.actor.weight_gradients(aw, cols, ga.data(), 0, 1);
  return ga;
}

// ||f - r|| / ||r||.
double relative_error(const std::vector<float>& f, const std::vector<double>& r) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    num += (f[i] - r[i]) * (f[i] - r[i]);
    den += r[i] * r[i];
  }
  return std::sqrt(num / den);
}

TEST(Ddpg, BellmanTargetsTerminalAndBootstrapped) {
  LearnerOptions o = small_options();
  o.actor_lr = o.critic_lr = 0.0;  // keep the networks fixed: targets are checkable
  Ddpg d(kObs, kAct, o);
  Batch b = random_batch(1);
  d.update(b);
  Nets n;
  const Eigen::MatrixXd s2 = b.next_obs.cast<double>();
  const Eigen::MatrixXd a2 = forward_ref(n.actor, to_double(d.actor_target_params()), s2);
  const Eigen::MatrixXd q2 =
      forward_ref(n.critic, to_double(d.critic_target_params()), stack(s2, a2));
  for (int j = 0; j < kBatch; ++j) {
    if (b.discount[j] == 0.0f) {
      EXPECT_EQ(d.targets()[j], b.reward[j]) << "terminal: y = r";
    } else {
      EXPECT_NEAR(d.targets()[j], b.reward[j] + 0.99 * q2(0, j), 1e-5) << "bootstrapped";
    }
  }
}

// The critic and actor gradients of an update against a double-precision
// computation of the same losses (whose gradient code is checked against
// finite differences in mlp_test).
void check_update_gradients(int threads) {
  LearnerOptions o = small_options();
  o.actor_lr = o.critic_lr = 0.0;
  o.threads = threads;
  o.final_layer_init = 0.3;  // non-trivial Q so the actor gradient is sizeable
  Ddpg d(kObs, kAct, o);
  Batch b = random_batch(2);
  d.update(b);
  Nets n;
  const std::vector<double> pa = to_double(d.actor_params()), pc = to_double(d.critic_params());
  const Eigen::MatrixXd s = b.obs.cast<double>(), a = b.action.cast<double>();
  // Critic: L = 1/B sum (y - Q)^2, dL/dQ = 2/B (Q - y).
  MlpWorkspace<double> cw = n.critic.make_workspace(kBatch);
  cw.input() = stack(s, a);
  n.critic.forward(pc.data(), cw, 0, kBatch);
  for (int j = 0; j < kBatch; ++j)
    cw.output_grad()(0, j) = 2.0 / kBatch * (cw.output()(0, j) - d.targets()[j]);
  n.critic.backward(pc.data(), cw, 0, kBatch, false);
  std::vector<double> gc(pc.size());
  n.critic.weight_gradients(cw, kBatch, gc.data(), 0, 1);
  // Actor: J = -1/B sum Q(s, mu(s)).
  const std::vector<double> ga = reference_actor_gradient(
      n, pa, pc, s, [](const Eigen::MatrixXd& mu) { return mu; },
      [](const Eigen::MatrixXd& mu) { return Eigen::MatrixXd::Ones(mu.rows(), mu.cols()); });
  EXPECT_LT(relative_error(d.critic_gradient(), gc), 1e-5);
  EXPECT_LT(relative_error(d.actor_gradient(), ga), 1e-5);
  EXPECT_GT(std::abs(ga[0]) + std::abs(ga[1]) + std::abs(ga[100]), 0.0);
}

TEST(Ddpg, UpdateGradientsMatchDoubleReference) { check_update_gradients(1); }
TEST(Ddpg, UpdateGradientsMatchDoubleReferenceTwoThreads) { check_update_gradients(2); }

TEST(Ddpg, SoftTargetUpdateAfterStep) {
  LearnerOptions o = small_options();
  o.tau = 0.25;
  Ddpg d(kObs, kAct, o);
  const std::vector<float> target0 = d.critic_target_params();
  Batch b = random_batch(3);
  d.update(b);
  const std::vector<float>& online = d.critic_params();
  const std::vector<float>& target = d.critic_target_params();
  for (std::size_t i = 0; i < online.size(); i += 37) {
    EXPECT_FLOAT_EQ(target[i], 0.25f * online[i] + 0.75f * target0[i]);
  }
}

// Q1'(s', mu'(s')) and Q2'(s', mu'(s')) of a batch, in double, from the
// target networks, without the smoothing noise.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> noise_free_twin_target_q(Ddpg& d, const Batch& b,
                                                                     const Nets& n) {
  const Eigen::MatrixXd s2 = b.next_obs.cast<double>();
  const Eigen::MatrixXd a2 = forward_ref(n.actor, to_double(d.actor_target_params()), s2);
  return {forward_ref(n.critic, to_double(d.critic_target_params(0)), stack(s2, a2)),
          forward_ref(n.critic, to_double(d.critic_target_params(1)), stack(s2, a2))};
}

TEST(Td3, TargetIsMinOfTwinsAndSmoothingIsClipped) {
  LearnerOptions o = small_options();
  o.algorithm = Algorithm::kTd3;
  o.actor_lr = o.critic_lr = 0.0;
  o.td3_target_noise = 5.0;
  o.td3_noise_clip = 0.0;    // clipped to nothing: must equal the noise-free target
  o.final_layer_init = 0.3;  // twins that disagree in sign from sample to sample
  Batch b = random_batch(4);
  Nets n;
  {
    Ddpg d(kObs, kAct, o);
    ASSERT_EQ(d.critic_count(), 2);
    EXPECT_NE(d.critic_params(0), d.critic_params(1));  // independently initialised
    // Same output bias, so which twin is smaller varies from sample to sample.
    d.critic_target_params(1).back() = d.critic_target_params(0).back();
    d.update(b);
    const auto [q1, q2] = noise_free_twin_target_q(d, b, n);
    int took_second = 0;
    for (int j = 0; j < kBatch; ++j) {
      const double qmin = std::min(q1(0, j), q2(0, j));
      took_second += q2(0, j) < q1(0, j);
      EXPECT_NEAR(d.targets()[j], b.reward[j] + b.discount[j] * qmin, 1e-5);
    }
    EXPECT_GT(took_second, 0);
    EXPECT_LT(took_second, kBatch);
  }
  {
    o.td3_noise_clip = 0.5;  // now the smoothing noise moves the target action
    Ddpg d(kObs, kAct, o);
    Batch b2 = b;
    d.update(b2);
    const auto [q1, q2] = noise_free_twin_target_q(d, b, n);
    double diff = 0;
    for (int j = 0; j < kBatch; ++j) {
      diff +=
          std::abs(d.targets()[j] - (b.reward[j] + b.discount[j] * std::min(q1(0, j), q2(0, j))));
    }
    EXPECT_GT(diff, 1e-4);
  }
}

TEST(Td3, ActionNoiseScaleZeroRemovesTheSmoothingOnThatAction) {
  // With every factor 0 the smoothed target equals the noise-free one, however
  // large the noise; with factors 1 it does not (the same case as above).
  LearnerOptions o = small_options();
  o.algorithm = Algorithm::kTd3;
  o.actor_lr = o.critic_lr = 0.0;
  o.td3_target_noise = 5.0;
  o.td3_noise_clip = 0.5;
  o.action_noise_scale.assign(kAct, 0.0);
  Batch b = random_batch(4);
  Nets n;
  Ddpg d(kObs, kAct, o);
  d.update(b);
  const auto [q1, q2] = noise_free_twin_target_q(d, b, n);
  for (int j = 0; j < kBatch; ++j) {
    EXPECT_NEAR(d.targets()[j], b.reward[j] + b.discount[j] * std::min(q1(0, j), q2(0, j)), 1e-5);
  }
  o.action_noise_scale.assign(kAct + 1, 1.0);
  EXPECT_THROW(Ddpg(kObs, kAct, o), std::invalid_argument);
}

TEST(Td3, ActorAndTargetsUpdateOnlyEveryDelaySteps) {
  LearnerOptions o = small_options();
  o.algorithm = Algorithm::kTd3;
  o.td3_policy_delay = 3;
  Ddpg d(kObs, kAct, o);
  const std::vector<float> a0 = d.actor_params(), t0 = d.critic_target_params(0);
  Batch b = random_batch(5);
  EXPECT_FALSE(d.update(b).actor_updated);
  EXPECT_FALSE(d.update(b).actor_updated);
  EXPECT_EQ(d.actor_params(), a0);
  EXPECT_EQ(d.critic_target_params(0), t0);
  EXPECT_TRUE(d.update(b).actor_updated);
  EXPECT_NE(d.actor_params(), a0);
  EXPECT_NE(d.critic_target_params(0), t0);
}

// The acting/exported policy is the moving average of the actor over actor
// steps: a_k = a_{k-1} + rho (theta_k - a_{k-1}), a_0 = theta_0, computed here
// in double from the recorded actor parameters; the training itself (actor,
// critics, targets) is bit for bit what it is without averaging, and a
// checkpoint carries the average.
TEST(Ddpg, PolicyAveragingActsAndExportsTheActorsMovingAverage) {
  for (int threads : {1, 2}) {
    LearnerOptions o = small_options();
    o.algorithm = Algorithm::kTd3;
    o.td3_policy_delay = 2;
    o.threads = threads;
    LearnerOptions avg = o;
    avg.policy_average_tau = 0.3;
    Ddpg plain(kObs, kAct, o), averaged(kObs, kAct, avg);
    std::vector<double> expected = to_double(averaged.actor_params());
    for (int u = 0; u < 6; ++u) {
      Batch b1 = random_batch(40 + u), b2 = random_batch(40 + u);
      plain.update(b1);
      if (averaged.update(b2).actor_updated) {
        for (std::size_t i = 0; i < expected.size(); ++i)
          expected[i] += 0.3 * (averaged.actor_params()[i] - expected[i]);
      }
    }
    EXPECT_EQ(plain.actor_params(), averaged.actor_params()) << "training unchanged";
    EXPECT_EQ(plain.critic_params(1), averaged.critic_params(1));
    EXPECT_EQ(plain.actor_target_params(), averaged.actor_target_params());
    ASSERT_EQ(averaged.policy_params().size(), expected.size());
    double max_gap = 0.0;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      EXPECT_NEAR(averaged.policy_params()[i], expected[i], 1e-5);
      max_gap = std::max(max_gap, std::abs(expected[i] - averaged.actor_params()[i]));
    }
    EXPECT_GT(max_gap, 1e-4) << "the average lags the actor";
    EXPECT_EQ(plain.policy_params(), plain.actor_params());
    // act() and export_actor() use the average.
    const Batch probe = random_batch(99);
    float a_avg[kAct], a_plain[kAct];
    averaged.act(probe.obs.col(0).data(), a_avg);
    plain.act(probe.obs.col(0).data(), a_plain);
    const Nets n;
    const Eigen::MatrixXd want =
        forward_ref(n.actor, expected, probe.obs.col(0).cast<double>().eval());
    for (int k = 0; k < kAct; ++k) EXPECT_NEAR(a_avg[k], want(k, 0), 1e-5);
    EXPECT_NE(a_avg[0], a_plain[0]);
    const policy::NetworkWeights w = averaged.export_actor();
    EXPECT_NEAR(w.layers[0].weight(0, 0), expected[0], 1e-5);
    // Checkpoints: the average round-trips; a state without one starts it at the actor.
    Ddpg restored(kObs, kAct, avg);
    restored.restore_state(averaged.save_state());
    EXPECT_EQ(restored.policy_params(), averaged.policy_params());
    Ddpg from_plain(kObs, kAct, avg);
    from_plain.restore_state(plain.save_state());
    EXPECT_EQ(from_plain.policy_params(), plain.actor_params());
  }
}

std::vector<float> train_weights(const LearnerOptions& o, int updates) {
  ReplayOptions ro;
  ro.capacity = 500;
  ro.prioritized = o.prioritized_replay;
  ReplayBuffer r(kObs, kAct, ro);
  common::Rng rng(77);
  for (int i = 0; i < 500; ++i) {
    float s[kObs], s2[kObs], a[kAct];
    for (float& v : s) v = float(rng.normal());
    for (float& v : s2) v = float(rng.normal());
    for (float& v : a) v = float(rng.uniform(-1, 1));
    r.add(s, a, float(rng.normal()), s2, 0.99f);
  }
  Ddpg d(kObs, kAct, o);
  for (int i = 0; i < updates; ++i) d.update_from(r);
  std::vector<float> w = d.actor_params();
  w.insert(w.end(), d.critic_params().begin(), d.critic_params().end());
  w.insert(w.end(), d.critic_target_params().begin(), d.critic_target_params().end());
  return w;
}

TEST(Ddpg, SameSeedSameWeightsBitForBit) {
  for (int threads : {1, 2}) {
    for (bool per : {false, true}) {
      LearnerOptions o = small_options();
      o.threads = threads;
      o.prioritized_replay = per;
      o.algorithm = per ? Algorithm::kTd3 : Algorithm::kDdpg;
      const auto w1 = train_weights(o, 30), w2 = train_weights(o, 30);
      EXPECT_EQ(w1, w2) << "threads " << threads << " per " << per;
      o.seed = 124;
      EXPECT_NE(train_weights(o, 30), w1);
    }
  }
}

// The actor's last-layer entries of action j start g_j times their usual
// initial value and move g_j times as far as Adam would move them: 0 freezes
// them at 0, 1 is bit-identical to the option unset, and a factor in between
// is the same step shortened (same for 2 threads).
TEST(Ddpg, ActorOutputStepScaleShortensThatActionsLastLayerSteps) {
  for (int threads : {1, 2}) {
    LearnerOptions o = small_options();
    o.threads = threads;
    const std::vector<float> init = Ddpg(kObs, kAct, o).actor_params();
    const std::vector<float> plain = train_weights(o, 1);
    // Initial values scaled as well (the layer is g * V).
    o.actor_output_step_scale = {1.0, 0.25};
    const std::vector<float> init_quarter = Ddpg(kObs, kAct, o).actor_params();
    o.actor_output_step_scale = {1.0, 1.0};
    EXPECT_EQ(train_weights(o, 1), plain) << threads;
    o.actor_output_step_scale = {1.0, 0.25};
    const std::vector<float> quarter = train_weights(o, 1);
    o.actor_output_step_scale = {1.0, 0.0};
    const std::vector<float> frozen = train_weights(o, 20);

    const std::int64_t pa = static_cast<std::int64_t>(init.size());
    const int in = static_cast<int>(small_options().hidden.back());
    const std::int64_t last0 = pa - (in * kAct + kAct);
    int moved_action0 = 0;
    for (std::int64_t i = last0; i < pa; ++i) {
      const std::int64_t e = i - last0;
      const int action =
          e < in * kAct ? static_cast<int>(e % kAct) : static_cast<int>(e - in * kAct);
      const auto u = static_cast<std::size_t>(i);
      if (action == 1) {
        EXPECT_FLOAT_EQ(init_quarter[u], 0.25f * init[u]) << e;
        EXPECT_EQ(frozen[u], 0.0f * init[u]) << "frozen entry " << e;
        EXPECT_NEAR(quarter[u] - init_quarter[u], 0.25f * (plain[u] - init[u]), 1e-7f) << e;
      } else {
        EXPECT_EQ(init_quarter[u], init[u]) << e;
        moved_action0 += frozen[u] != init[u];
        EXPECT_NEAR(quarter[u], plain[u], 1e-7f) << e;  // the other action: Adam's own step
      }
    }
    EXPECT_GT(moved_action0, 0);
  }
  LearnerOptions wrong = small_options();
  wrong.actor_output_step_scale = {1.0};
  EXPECT_THROW(Ddpg(kObs, kAct, wrong), std::invalid_argument);
}

// Rate feedback: action k damped by observation element kRateIndex[k].
const std::vector<int> kRateIndex = {3, 1};
const std::vector<double> kRateGain = {0.6, 0.3};

// clamp(mu - g .* s[index], -1, 1) per column, in double.
Eigen::MatrixXd damped(const Eigen::MatrixXd& mu, const Eigen::MatrixXd& s) {
  Eigen::MatrixXd a = mu;
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (int k = 0; k < kAct; ++k)
      a(k, j) = std::clamp(mu(k, j) - kRateGain[k] * s(kRateIndex[k], j), -1.0, 1.0);
  return a;
}

// d damped / d mu: 1 where the clamp is inactive, 0 where it saturates.
Eigen::MatrixXd damped_passes(const Eigen::MatrixXd& mu, const Eigen::MatrixXd& s) {
  Eigen::MatrixXd pass(mu.rows(), mu.cols());
  for (Eigen::Index j = 0; j < mu.cols(); ++j)
    for (int k = 0; k < kAct; ++k)
      pass(k, j) = std::abs(mu(k, j) - kRateGain[k] * s(kRateIndex[k], j)) > 1.0 ? 0.0 : 1.0;
  return pass;
}

class RateFeedbackUpdate : public ::testing::TestWithParam<int> {};  // threads

TEST_P(RateFeedbackUpdate, EntersTheTargetAndTheActorStep) {
  LearnerOptions o = small_options();
  o.threads = GetParam();
  o.actor_lr = o.critic_lr = 0.0;
  o.final_layer_init = 0.3;
  o.joint_rate_feedback = kRateGain;
  Ddpg d(kObs, kAct, o, kRateIndex);
  ASSERT_FALSE(d.rate_feedback().empty());
  Batch b = random_batch(7);
  b.obs *= 3.0f;  // rates large enough that the clamp acts on some samples
  b.next_obs *= 3.0f;
  d.update(b);
  Nets n;
  const Eigen::MatrixXd s = b.obs.cast<double>(), s2 = b.next_obs.cast<double>();
  // Target: y = r + discount * Q'(s', clamp(mu'(s') - g s'[i], -1, 1)).
  const Eigen::MatrixXd a2 =
      damped(forward_ref(n.actor, to_double(d.actor_target_params()), s2), s2);
  EXPECT_GT((a2.array().abs() == 1.0).count(), 0) << "no sample reached the clamp";
  const Eigen::MatrixXd q2 =
      forward_ref(n.critic, to_double(d.critic_target_params()), stack(s2, a2));
  for (int j = 0; j < kBatch; ++j)
    EXPECT_NEAR(d.targets()[j], b.reward[j] + b.discount[j] * q2(0, j), 1e-5) << j;
  // Actor: ascend Q(s, clamp(mu(s) - g s[i])); where the clamp saturates,
  // the action does not depend on mu and that sample teaches mu nothing.
  const std::vector<double> pa = to_double(d.actor_params());
  const Eigen::MatrixXd mu = forward_ref(n.actor, pa, s);
  EXPECT_GT((damped_passes(mu, s).array() == 0.0).count(), 0) << "no actor-step sample saturated";
  const auto to_action = [&s](const Eigen::MatrixXd& m) { return damped(m, s); };
  const std::vector<double> ga =
      reference_actor_gradient(n, pa, to_double(d.critic_params()), s, to_action,
                               [&s](const Eigen::MatrixXd& m) { return damped_passes(m, s); });
  EXPECT_LT(relative_error(d.actor_gradient(), ga), 1e-5);
  // The straight-through gradient (the clamp ignored) is a different one.
  const std::vector<double> straight = reference_actor_gradient(
      n, pa, to_double(d.critic_params()), s, to_action,
      [](const Eigen::MatrixXd& m) { return Eigen::MatrixXd::Ones(m.rows(), m.cols()); });
  EXPECT_GT(relative_error(d.actor_gradient(), straight), 1e-3);
  // And it matters: the same learner without feedback computes other targets.
  LearnerOptions plain_options = o;
  plain_options.joint_rate_feedback.clear();
  Ddpg plain(kObs, kAct, plain_options);
  Batch b2 = random_batch(7);
  b2.obs *= 3.0f;
  b2.next_obs *= 3.0f;
  plain.update(b2);
  EXPECT_GT((plain.targets() - d.targets()).cwiseAbs().maxCoeff(), 1e-3f);
}

INSTANTIATE_TEST_SUITE_P(Ddpg, RateFeedbackUpdate, ::testing::Values(1, 2));

// TD3 with normalised observations: the target action is
// clamp(clamp(mu'(norm(s')) - g * raw dq', -1, 1) + smoothing noise, -1, 1).
TEST(Td3, RateFeedbackOnRawRatesComesBeforeTheSmoothingNoise) {
  LearnerOptions o = small_options();
  o.algorithm = Algorithm::kTd3;
  o.actor_lr = o.critic_lr = 0.0;
  o.final_layer_init = 0.3;
  o.normalize_observations = true;
  o.td3_target_noise = 0.3;
  o.joint_rate_feedback = kRateGain;
  Ddpg d(kObs, kAct, o, kRateIndex);
  const Eigen::MatrixXf seen =
      Eigen::MatrixXf::Random(kObs, 300) * 2.0f + Eigen::MatrixXf::Constant(kObs, 300, 0.5f);
  d.observe(seen);
  const policy::NormalizerState norm = d.export_normalizer();
  Batch b = random_batch(8);
  b.next_obs *= 3.0f;
  const Eigen::MatrixXd raw_next = b.next_obs.cast<double>();
  d.update(b);  // normalises b in place
  Eigen::MatrixXd s2 = raw_next;
  for (Eigen::Index j = 0; j < s2.cols(); ++j)
    for (Eigen::Index i = 0; i < s2.rows(); ++i)
      s2(i, j) = std::clamp((raw_next(i, j) - norm.mean(i)) / norm.stddev(i), -5.0, 5.0);
  // The smoothing noise as Ddpg draws it: stream 2 of the seed, sample-major.
  common::Rng noise(common::derive_seed(o.seed, 2));
  Eigen::MatrixXd a2 =
      damped(forward_ref(Nets{}.actor, to_double(d.actor_target_params()), s2), raw_next);
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < kAct; ++i)
      a2(i, j) = std::clamp(a2(i, j) + std::clamp(0.3 * noise.normal(), -0.5, 0.5), -1.0, 1.0);
  Nets n;
  const Eigen::MatrixXd q1 =
      forward_ref(n.critic, to_double(d.critic_target_params(0)), stack(s2, a2));
  const Eigen::MatrixXd q2 =
      forward_ref(n.critic, to_double(d.critic_target_params(1)), stack(s2, a2));
  for (int j = 0; j < kBatch; ++j) {
    EXPECT_NEAR(d.targets()[j], b.reward[j] + b.discount[j] * std::min(q1(0, j), q2(0, j)), 1e-4)
        << j;
  }
}

TEST(Ddpg, RateFeedbackActsOnTheRawObservationNotTheNormalisedOne) {
  LearnerOptions o = small_options();
  o.normalize_observations = true;
  o.final_layer_init = 0.3;
  LearnerOptions damped_options = o;
  damped_options.joint_rate_feedback = kRateGain;
  Ddpg plain(kObs, kAct, o);  // same seed: same initial actor
  Ddpg with(kObs, kAct, damped_options, kRateIndex);
  const Eigen::MatrixXf seen =
      Eigen::MatrixXf::Random(kObs, 200) * 4.0f + Eigen::MatrixXf::Ones(kObs, 200);
  plain.observe(seen);
  with.observe(seen);
  float obs[kObs] = {0.3f, 1.5f, -2.0f, -0.4f, 0.9f};
  float a_plain[kAct], a_with[kAct];
  plain.act(obs, a_plain);
  with.act(obs, a_with);
  EXPECT_NEAR(a_with[0], std::clamp(a_plain[0] - 0.6f * obs[3], -1.0f, 1.0f), 1e-6f);
  EXPECT_NEAR(a_with[1], std::clamp(a_plain[1] - 0.3f * obs[1], -1.0f, 1.0f), 1e-6f);
  EXPECT_NE(a_with[1], a_plain[1]);
  const policy::RateFeedback& f = with.rate_feedback();
  EXPECT_EQ(f.observation_index, kRateIndex);
  EXPECT_FLOAT_EQ(f.gain(0), 0.6f);
  EXPECT_TRUE(plain.rate_feedback().empty());
}

// Decisions held over K > 1 steps: the feedback acts inside the hold (the
// environment's part), so the update and act() are those of a learner
// without feedback, bit for bit, while the snapshot still carries it.
TEST(Ddpg, WithHeldDecisionsTheRateFeedbackStaysOutOfTheUpdateButInTheSnapshot) {
  LearnerOptions o = small_options();
  o.final_layer_init = 0.3;
  o.decision_interval = 4;
  LearnerOptions damped_options = o;
  damped_options.joint_rate_feedback = kRateGain;
  Ddpg plain(kObs, kAct, o);
  Ddpg held(kObs, kAct, damped_options, kRateIndex);
  for (int u = 0; u < 3; ++u) {
    Batch b1 = random_batch(11 + u), b2 = random_batch(11 + u);
    b1.obs *= 3.0f;
    b1.next_obs *= 3.0f;
    b2.obs *= 3.0f;
    b2.next_obs *= 3.0f;
    plain.update(b1);
    held.update(b2);
    EXPECT_EQ(plain.targets(), held.targets()) << "update " << u;
  }
  EXPECT_EQ(plain.actor_params(), held.actor_params());
  float obs[kObs] = {0.3f, 1.5f, -2.0f, -0.4f, 0.9f};
  float a_plain[kAct], a_held[kAct];
  plain.act(obs, a_plain);
  held.act(obs, a_held);
  EXPECT_EQ(a_plain[0], a_held[0]);
  EXPECT_EQ(a_plain[1], a_held[1]);
  ASSERT_FALSE(held.rate_feedback().empty());
  EXPECT_EQ(held.rate_feedback().observation_index, kRateIndex);
  // With K = 1 the same feedback does change the update (RateFeedbackUpdate).
  damped_options.decision_interval = 1;
  Ddpg every_step(kObs, kAct, damped_options, kRateIndex);
  Batch b = random_batch(11);
  b.obs *= 3.0f;
  b.next_obs *= 3.0f;
  every_step.update(b);
  Ddpg plain_again(kObs, kAct, o);
  Batch c = random_batch(11);
  c.obs *= 3.0f;
  c.next_obs *= 3.0f;
  plain_again.update(c);
  EXPECT_NE(every_step.targets(), plain_again.targets());
}

TEST(Ddpg, RateFeedbackNeedsOneGainAndOneIndexPerAction) {
  LearnerOptions o = small_options();
  o.joint_rate_feedback = {0.5};
  EXPECT_THROW(Ddpg(kObs, kAct, o, {1}), std::invalid_argument);  // one gain, two actions
  o.joint_rate_feedback = kRateGain;
  EXPECT_THROW(Ddpg(kObs, kAct, o), std::invalid_argument);             // no indices
  EXPECT_THROW(Ddpg(kObs, kAct, o, {1, kObs}), std::invalid_argument);  // outside the observation
  o.joint_rate_feedback.clear();
  EXPECT_THROW(Ddpg(kObs, kAct, o, {1, 2}), std::invalid_argument);  // indices without gains
  o.joint_rate_feedback = {0.5, -0.1};
  EXPECT_THROW(validate(o), std::invalid_argument);
}

TEST(LearnerOptions, LoadsYamlAndRejectsUnknownKeys) {
  const auto m = common::ConfigMap::parse(
      "hidden: [64, 32]\nalgorithm: td3\ntau: 0.005\nreplay_capacity: 1000000\nn_step: 3\n"
      "noise: ou\nthreads: 2\nseed: 9\n",
      "test.yaml");
  const LearnerOptions o = load_learner_options(m);
  EXPECT_EQ(o.hidden, (std::vector<int>{64, 32}));
  EXPECT_EQ(o.algorithm, Algorithm::kTd3);
  EXPECT_DOUBLE_EQ(o.tau, 0.005);
  EXPECT_EQ(o.replay_capacity, 1000000);
  EXPECT_EQ(o.n_step, 3);
  EXPECT_EQ(o.noise, NoiseKind::kOrnsteinUhlenbeck);
  EXPECT_EQ(o.threads, 2);
  EXPECT_EQ(o.seed, 9u);
  EXPECT_DOUBLE_EQ(o.gamma, 0.99);  // spec §6 defaults kept
  EXPECT_EQ(o.batch_size, 128);
  EXPECT_THROW(load_learner_options(common::ConfigMap::parse("taus: 0.1\n", "t.yaml")),
               common::ConfigError);
  EXPECT_THROW(load_learner_options(common::ConfigMap::parse("gamma: 1.5\n", "t.yaml")),
               common::ConfigError);
  EXPECT_THROW(load_learner_options(common::ConfigMap::parse("algorithm: sac\n", "t.yaml")),
               common::ConfigError);
  EXPECT_EQ(load_learner_options(
                common::ConfigMap::parse("action_noise_scale: [1, 0.5, 0.05]\n", "t.yaml"))
                .action_noise_scale,
            (std::vector<double>{1, 0.5, 0.05}));
  EXPECT_THROW(
      load_learner_options(common::ConfigMap::parse("action_noise_scale: [1, 2]\n", "t.yaml")),
      common::ConfigError);
  EXPECT_EQ(load_learner_options(
                common::ConfigMap::parse("joint_rate_feedback: [0.25, 1, 0.039]\n", "t.yaml"))
                .joint_rate_feedback,
            (std::vector<double>{0.25, 1, 0.039}));
  EXPECT_THROW(
      load_learner_options(common::ConfigMap::parse("joint_rate_feedback: [1, -2]\n", "t.yaml")),
      common::ConfigError);
  EXPECT_THROW(
      load_learner_options(common::ConfigMap::parse("joint_rate_feedback: []\n", "t.yaml")),
      common::ConfigError);
  EXPECT_EQ(load_learner_options(common::ConfigMap::parse("decision_interval: 8\n", "t.yaml"))
                .decision_interval,
            8);
  for (const char* bad :
       {"decision_interval: 0\n", "decision_interval: 1001\n", "decision_interval: 2.5\n"}) {
    EXPECT_THROW(load_learner_options(common::ConfigMap::parse(bad, "t.yaml")), common::ConfigError)
        << bad;
  }
  const LearnerOptions def = load_learner_options(common::ConfigMap::parse("{}", "t.yaml"));
  EXPECT_EQ(def.decision_interval, 1);
  EXPECT_TRUE(def.joint_rate_feedback.empty());
  EXPECT_EQ(def.hidden, (std::vector<int>{400, 300}));
  EXPECT_DOUBLE_EQ(def.tau, 0.001);
  EXPECT_EQ(def.replay_capacity, 50000);
}

// Contextual bandit: s ~ U(-1, 1)^2, reward -(a - 0.8 s0)^2, every step
// terminal (y = r). The critic must fit Q and the actor climb it to a ~ 0.8 s0.
TEST(DdpgLearning, ContextualBanditImproves) {
  LearnerOptions o;
  o.hidden = {32, 32};
  o.batch_size = 64;
  o.tau = 0.01;
  o.seed = 5;
  const int od = 2, ad = 1;
  Ddpg d(od, ad, o);
  ReplayOptions ro;
  ro.capacity = 4000;
  ReplayBuffer r(od, ad, ro);
  common::Rng rng(6);
  auto reward = [](const float* s, float a) { return -(a - 0.8f * s[0]) * (a - 0.8f * s[0]); };
  auto policy_return = [&]() {
    common::Rng er(1000);
    double total = 0;
    for (int i = 0; i < 500; ++i) {
      float s[2] = {float(er.uniform(-1, 1)), float(er.uniform(-1, 1))}, a;
      d.act(s, &a);
      total += reward(s, a);
    }
    return total / 500;
  };
  const double before = policy_return();
  double first_loss = 0, last_loss = 0;
  for (int step = 0; step < 3000; ++step) {
    float s[2] = {float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))}, a, s2[2] = {0, 0};
    d.act(s, &a);
    a = std::clamp(a + float(rng.normal(0, 0.3)), -1.0f, 1.0f);
    r.add(s, &a, reward(s, a), s2, 0.0f);
    if (r.size() >= 256) {
      const UpdateStats st = d.update_from(r);
      if (first_loss == 0) first_loss = st.critic_loss;
      last_loss = 0.99 * last_loss + 0.01 * st.critic_loss;
    }
  }
  const double after = policy_return();
  EXPECT_LT(after, 0.0);
  EXPECT_GT(after, -0.01) << "before " << before;
  EXPECT_GT(after, before);
  EXPECT_LT(last_loss, first_loss);
}

// One-step bandit with reward a (Q = a, every step terminal): a plain actor
// climbs to the tanh limit a = 1; with the action L2 term the objective is
// a - l2 a^2, maximised at a = 1 / (2 l2).
double bandit_action_after_training(double action_l2) {
  LearnerOptions o;
  o.hidden = {16, 16};
  o.batch_size = 64;
  o.tau = 0.01;
  o.seed = 9;
  o.actor_action_l2 = action_l2;
  Ddpg d(1, 1, o);
  ReplayOptions ro;
  ro.capacity = 4000;
  ReplayBuffer r(1, 1, ro);
  common::Rng rng(10);
  for (int step = 0; step < 2500; ++step) {
    float s = float(rng.uniform(-1, 1)), a, s2 = 0;
    a = float(rng.uniform(-1, 1));  // uniform actions: the critic sees the whole line
    r.add(&s, &a, a, &s2, 0.0f);
    if (r.size() >= 256) d.update_from(r);
  }
  double mean = 0;
  for (int i = 0; i < 20; ++i) {
    float s = -1.0f + 0.1f * float(i), a;
    d.act(&s, &a);
    mean += a / 20.0;
  }
  return mean;
}

TEST(DdpgLearning, ActionL2KeepsTheActorOffSaturation) {
  EXPECT_GT(bandit_action_after_training(0.0), 0.9);
  EXPECT_NEAR(bandit_action_after_training(2.0), 0.25, 0.1);
  LearnerOptions bad;
  bad.actor_action_l2 = -1.0;
  EXPECT_THROW(validate(bad), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::learner
