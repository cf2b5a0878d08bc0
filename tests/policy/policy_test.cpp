#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include "freefloat/common/random.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

namespace freefloat::policy {
namespace {

using ::testing::HasSubstr;

// 2 inputs -> 2 ReLU -> 2 tanh, with a normaliser that clips one input.
PolicySnapshot tiny_snapshot() {
  PolicySnapshot s;
  DenseLayer l1;
  l1.weight.resize(2, 2);
  l1.weight << 1.0f, -1.0f, 0.5f, 0.5f;
  l1.bias.resize(2);
  l1.bias << 0.5f, -1.0f;
  l1.activation = Activation::kRelu;
  DenseLayer l2;
  l2.weight.resize(2, 2);
  l2.weight << 0.25f, -0.5f, 1.0f, 2.0f;
  l2.bias.resize(2);
  l2.bias << 0.1f, -1.0f;
  l2.activation = Activation::kTanh;
  s.network.layers = {l1, l2};
  s.normalizer.mean.resize(2);
  s.normalizer.mean << 1.0f, -1.0f;
  s.normalizer.stddev.resize(2);
  s.normalizer.stddev << 2.0f, 0.5f;
  s.normalizer.clip = 3.0f;
  s.torque_limits.resize(2);
  s.torque_limits << 6.0f, 3.0f;
  s.metadata.observation_names = {"a", "b"};
  s.metadata.action_names = {"u1", "u2"};
  return s;
}

TEST(Policy, MatchesHandComputedTinyNetwork) {
  const Policy policy(tiny_snapshot());
  auto ws = policy.make_workspace();
  Eigen::VectorXf obs(2);
  obs << 3.0f, 1.0f;
  // x = ((3-1)/2, (1+1)/0.5) = (1, 4) -> clipped to (1, 3)
  // h = relu((1-3+0.5, 0.5+1.5-1)) = (0, 1)
  // a = tanh((0 - 0.5 + 0.1, 0 + 2 - 1)) = tanh(-0.4, 1)
  Eigen::VectorXf a(2), tau(2);
  policy.act(obs, a, ws);
  EXPECT_NEAR(a(0), std::tanh(-0.4), 1e-6);
  EXPECT_NEAR(a(1), std::tanh(1.0), 1e-6);
  policy.torques(obs, tau, ws);
  EXPECT_NEAR(tau(0), 6.0 * std::tanh(-0.4), 1e-5);
  EXPECT_NEAR(tau(1), 3.0 * std::tanh(1.0), 1e-5);
}

TEST(Policy, NormaliserIsAppliedAndClipped) {
  PolicySnapshot s = tiny_snapshot();
  const Policy with(s);
  s.normalizer = {};
  const Policy without(s);
  auto ws1 = with.make_workspace();
  auto ws2 = without.make_workspace();
  // Feeding the normalised (and clipped) observation to the policy without
  // a normaliser must give the same actions.
  Eigen::VectorXf raw(2), normalised(2), a1(2), a2(2);
  raw << 9.0f, 0.0f;
  normalised << 3.0f, 2.0f;  // (8/2 = 4 -> clip 3, 1/0.5 = 2)
  with.act(raw, a1, ws1);
  without.act(normalised, a2, ws2);
  EXPECT_FLOAT_EQ(a1(0), a2(0));
  EXPECT_FLOAT_EQ(a1(1), a2(1));
  // And differ from feeding the raw observation unnormalised.
  without.act(raw, a2, ws2);
  EXPECT_GT((a1 - a2).cwiseAbs().maxCoeff(), 1e-3f);
}

class BatchEqualsSingle : public ::testing::TestWithParam<bool> {};  // with rate feedback?

TEST_P(BatchEqualsSingle, InEveryChunk) {
  RandomPolicyOptions o;
  o.hidden = {400, 300};
  PolicySnapshot s = make_random_snapshot(o);
  if (GetParam()) {  // each chunk must damp with its own columns' rates
    s.rate_feedback.observation_index = {6, 7, 8, 9, 10, 11};
    s.rate_feedback.gain = Eigen::VectorXf::Constant(6, 0.2f);
  }
  const Policy policy(s);
  auto ws = policy.make_workspace(64);  // 150 observations run in 3 chunks
  common::Rng rng(7);
  Eigen::MatrixXf obs(32, 150);
  for (Eigen::Index i = 0; i < obs.size(); ++i)
    obs.data()[i] = static_cast<float>(rng.normal(0, 3));
  Eigen::MatrixXf batch(6, 150), tau_batch(6, 150);
  policy.act_batch(obs, batch, ws);
  policy.torques_batch(obs, tau_batch, ws);
  // Row-major (env pool) layout through transpose(): the same values.
  using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMatrixXf rows = obs.transpose();
  RowMatrixXf rows_out(150, 6);
  policy.act_batch(rows.transpose(), rows_out.transpose(), ws);
  EXPECT_EQ(Eigen::MatrixXf(rows_out.transpose()), batch);
  Eigen::VectorXf single(6), tau(6);
  for (Eigen::Index c = 0; c < obs.cols(); ++c) {
    policy.act(obs.col(c), single, ws);
    policy.torques(Eigen::VectorXf(obs.col(c)), tau, ws);
    ASSERT_LT((batch.col(c) - single).cwiseAbs().maxCoeff(), 1e-5f) << "column " << c;
    ASSERT_LT((tau_batch.col(c) - tau).cwiseAbs().maxCoeff(), 6e-5f) << "column " << c;
    ASSERT_LE(single.cwiseAbs().maxCoeff(), 1.0f);
  }
}

INSTANTIATE_TEST_SUITE_P(Policy, BatchEqualsSingle, ::testing::Bool());

TEST(Policy, DoubleObservationsGiveTheSameActions) {
  const Policy policy(make_random_snapshot({}));
  auto ws = policy.make_workspace(1);
  common::Rng rng(3);
  Eigen::VectorXd obs(32);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs(i) = rng.normal();
  Eigen::VectorXf a_d(6), a_f(6);
  policy.act(obs, a_d, ws);
  policy.act(Eigen::VectorXf(obs.cast<float>()), a_f, ws);
  EXPECT_EQ(a_d, a_f);
}

TEST(Policy, RejectsWrongSizesAndNonFiniteInputs) {
  const Policy policy(tiny_snapshot());
  auto ws = policy.make_workspace();
  Eigen::VectorXf out(2);
  Eigen::VectorXf three(3);
  three.setZero();
  EXPECT_THAT([&] { policy.act(three, out, ws); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("observation has 3 values; the policy needs 2")));
  Eigen::VectorXf obs(2);
  obs << 0.0f, std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT([&] { policy.act(obs, out, ws); }, ::testing::ThrowsMessage<std::invalid_argument>(
                                                     HasSubstr("observation element 1 is nan")));
  Eigen::VectorXd big(2);
  big << 1e300, 0.0;  // finite double, infinite float
  EXPECT_THAT([&] { policy.act(big, out, ws); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("element 0 is inf")));
  Eigen::MatrixXf batch = Eigen::MatrixXf::Zero(2, 5);
  batch(0, 4) = -std::numeric_limits<float>::infinity();
  Eigen::MatrixXf bout(2, 5);
  EXPECT_THAT([&] { policy.act_batch(batch, bout, ws); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("element 0 of batch column 4 is -inf")));
  Eigen::MatrixXf wrong(2, 4);
  EXPECT_THAT([&] { policy.act_batch(Eigen::MatrixXf::Zero(2, 5), wrong, ws); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("must be 2 x 5")));
  Eigen::VectorXf short_out(1);
  EXPECT_THROW(policy.act(Eigen::VectorXf::Zero(2), short_out, ws), std::invalid_argument);
}

TEST(Policy, RejectsAWorkspaceOfAnotherPolicy) {
  const Policy tiny(tiny_snapshot());
  RandomPolicyOptions o;
  o.observation_size = 2;
  o.action_size = 2;
  o.hidden = {3};
  const Policy other(make_random_snapshot(o));
  auto ws = other.make_workspace();
  Eigen::VectorXf out(2);
  EXPECT_THAT([&] { tiny.act(Eigen::VectorXf::Zero(2), out, ws); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("make_workspace")));
  EXPECT_THROW(tiny.make_workspace(0), std::invalid_argument);
}

TEST(Policy, ConstructorRejectsInconsistentParts) {
  PolicySnapshot s = tiny_snapshot();
  s.network.layers[1].activation = Activation::kRelu;
  EXPECT_THAT([&] { Policy p(s); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("must be tanh")));
  s = tiny_snapshot();
  s.normalizer.stddev(1) = 0.0f;
  EXPECT_THAT([&] { Policy p(s); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("stddev element 1 is 0")));
  s = tiny_snapshot();
  s.torque_limits.resize(1);
  s.torque_limits << 1.0f;
  EXPECT_THAT([&] { Policy p(s); }, ::testing::ThrowsMessage<std::invalid_argument>(
                                        HasSubstr("1 torque limits for 2 network outputs")));
}

// tiny_snapshot with action k damped by the raw value of input 1 - k.
PolicySnapshot damped_snapshot() {
  PolicySnapshot s = tiny_snapshot();
  s.rate_feedback.observation_index = {1, 0};
  s.rate_feedback.gain.resize(2);
  s.rate_feedback.gain << 0.5f, 0.25f;
  return s;
}

TEST(Policy, RateFeedbackSubtractsGainTimesTheRawInputAndClamps) {
  const Policy policy(damped_snapshot());
  auto ws = policy.make_workspace();
  Eigen::VectorXf obs(2), a(2), tau(2);
  obs << 3.0f, 1.0f;  // network output tanh(-0.4), tanh(1) (MatchesHandComputedTinyNetwork)
  policy.act(obs, a, ws);
  // The raw inputs (1 and 3), not the normalised ones (3 and 1).
  EXPECT_NEAR(a(0), std::tanh(-0.4) - 0.5 * 1.0, 1e-6);
  EXPECT_NEAR(a(1), std::tanh(1.0) - 0.25 * 3.0, 1e-6);
  policy.torques(obs, tau, ws);
  EXPECT_NEAR(tau(0), 6.0 * (std::tanh(-0.4) - 0.5), 1e-5);
  EXPECT_NEAR(tau(1), 3.0 * (std::tanh(1.0) - 0.75), 1e-5);
  // Large rates saturate at the action bounds, both ways.
  obs << -40.0f, 40.0f;
  policy.act(obs, a, ws);
  EXPECT_EQ(a(0), -1.0f);
  EXPECT_EQ(a(1), 1.0f);
  // The double overload and the batch path give the same values.
  Eigen::MatrixXf batch(2, 3);
  batch << 3.0f, -40.0f, 0.2f, 1.0f, 40.0f, -0.7f;
  Eigen::MatrixXf out(2, 3);
  policy.act_batch(batch, out, ws);
  for (Eigen::Index c = 0; c < batch.cols(); ++c) {
    const Eigen::VectorXd obs_d = batch.col(c).cast<double>();
    policy.act(obs_d, a, ws);
    EXPECT_NEAR((out.col(c) - a).cwiseAbs().maxCoeff(), 0.0f, 1e-6f) << "column " << c;
  }
  // Without feedback the same inputs give different actions.
  const Policy plain(tiny_snapshot());
  auto ws_plain = plain.make_workspace();
  Eigen::VectorXf b(2);
  plain.act(batch.col(2), b, ws_plain);
  policy.act(batch.col(2), a, ws);
  EXPECT_NEAR(a(0), b(0) - 0.5f * -0.7f, 1e-6f);
  EXPECT_NEAR(a(1), b(1) - 0.25f * 0.2f, 1e-6f);
}

TEST(Controller, WithADecisionIntervalOfOneIsPolicyAct) {
  const Policy policy(damped_snapshot());
  auto ws = policy.make_workspace();
  Controller controller(policy);
  controller.reset();
  common::Rng rng(3);
  Eigen::VectorXf obs(2), a(2), b(2);
  for (int step = 0; step < 20; ++step) {
    obs << static_cast<float>(rng.uniform(-3, 3)), static_cast<float>(rng.uniform(-3, 3));
    EXPECT_TRUE(controller.decides_next());
    controller.act(obs, a, ws);
    policy.act(obs, b, ws);
    EXPECT_EQ(a, b) << "step " << step;
  }
}

TEST(Controller, HoldsTheNetworksDecisionAndDampsItOnEveryStep) {
  PolicySnapshot s = damped_snapshot();
  s.decision_interval = 3;
  const Policy policy(s);
  EXPECT_EQ(policy.decision_interval(), 3);
  auto ws = policy.make_workspace();
  Controller controller(policy);
  controller.reset();
  common::Rng rng(5);
  Eigen::VectorXf obs(2), a(2), decision(2), expected(2), tau(2);
  for (int step = 0; step < 11; ++step) {  // the last one, step 10, holds step 9's decision
    obs << static_cast<float>(rng.uniform(-3, 3)), static_cast<float>(rng.uniform(-3, 3));
    EXPECT_EQ(controller.decides_next(), step % 3 == 0) << "step " << step;
    if (step % 3 == 0) policy.decide(obs, decision, ws);  // the network runs on steps 0, 3, 6, 9
    controller.act(obs, a, ws);
    expected = decision;
    policy.apply_feedback(obs, expected);  // the feedback on this step's rates
    EXPECT_EQ(a, expected) << "step " << step;
  }
  // The held decision is not the network's output on the later steps.
  Eigen::VectorXf fresh(2);
  policy.act(obs, fresh, ws);
  EXPECT_NE(a, fresh);
  // reset() starts a new decision at once; torques() scales by the limits.
  controller.act(obs, a, ws);  // step 11: held
  controller.reset();
  controller.torques(obs, tau, ws);
  EXPECT_NEAR(tau(0), 6.0f * fresh(0), 1e-6f);
  EXPECT_NEAR(tau(1), 3.0f * fresh(1), 1e-6f);
  // A NaN observation throws and leaves the hold where it was.
  controller.reset();
  obs(0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(controller.act(obs, a, ws), std::invalid_argument);
  EXPECT_TRUE(controller.decides_next());
}

TEST(Policy, ConstructorRejectsABadDecisionInterval) {
  for (const int bad : {0, -1, 1001}) {
    PolicySnapshot s = tiny_snapshot();
    s.decision_interval = bad;
    EXPECT_THAT([&] { Policy p(s); }, ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr(
                                          "decision interval is " + std::to_string(bad))));
  }
}

TEST(Policy, ConstructorRejectsBadRateFeedback) {
  const auto rejects = [](PolicySnapshot s, const char* message) {
    EXPECT_THAT([&] { Policy p(s); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr(message)));
  };
  PolicySnapshot s = damped_snapshot();
  s.rate_feedback.observation_index = {1};
  rejects(s, "rate feedback has 2 gains and 1 observation indices for 2 network outputs");
  s = damped_snapshot();
  s.rate_feedback.gain(1) = -0.1f;
  rejects(s, "rate feedback gain 1 is -0.1 (must be finite and >= 0)");
  s = damped_snapshot();
  s.rate_feedback.gain(0) = std::numeric_limits<float>::quiet_NaN();
  rejects(s, "rate feedback gain 0 is nan");
  s = damped_snapshot();
  s.rate_feedback.observation_index = {1, 2};
  rejects(s, "rate feedback of output 1 reads observation element 2, outside the 2 network inputs");
}

TEST(Policy, ConcurrentCallsWithOwnWorkspacesAgree) {
  const Policy policy(make_random_snapshot({}));
  Eigen::VectorXf obs = Eigen::VectorXf::LinSpaced(32, -2.0f, 2.0f);
  Eigen::VectorXf expected(6);
  auto ws0 = policy.make_workspace(1);
  policy.act(obs, expected, ws0);
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      auto ws = policy.make_workspace(1);
      Eigen::VectorXf a(6);
      for (int k = 0; k < 200; ++k) {
        policy.act(obs, a, ws);
        if (a != expected) ++mismatches[t];
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
}

TEST(RandomPolicy, IsSeededAndValid) {
  RandomPolicyOptions o;
  o.hidden = {8, 5};
  const PolicySnapshot a = make_random_snapshot(o);
  const PolicySnapshot b = make_random_snapshot(o);
  o.seed = 2;
  const PolicySnapshot c = make_random_snapshot(o);
  EXPECT_NO_THROW(validate_snapshot(a));
  ASSERT_EQ(a.network.layers.size(), 3u);
  EXPECT_EQ(a.network.layers[0].weight, b.network.layers[0].weight);
  EXPECT_NE(a.network.layers[0].weight, c.network.layers[0].weight);
  EXPECT_EQ(a.network.layers[1].weight.rows(), 5);
  EXPECT_EQ(a.network.output_size(), 6);
  o.hidden = {0};
  EXPECT_THROW(make_random_snapshot(o), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::policy
