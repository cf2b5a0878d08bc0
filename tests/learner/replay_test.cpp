#include <freefloat/common/random.hpp>
#include <freefloat/learner/normalizer.hpp>
#include <freefloat/learner/replay.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace freefloat::learner {
namespace {

void add_numbered(ReplayBuffer& r, int k) {
  std::vector<float> s(static_cast<std::size_t>(r.obs_dim()), float(k));
  std::vector<float> a(static_cast<std::size_t>(r.act_dim()), float(-k));
  std::vector<float> s2(s.size(), float(k + 1));
  r.add(s.data(), a.data(), float(10 * k), s2.data(), k % 2 ? 0.0f : 0.99f);
}

TEST(Replay, RingOverwritesOldestAndKeepsFields) {
  ReplayOptions o;
  o.capacity = 3;
  ReplayBuffer r(2, 1, o);
  for (int k = 0; k < 5; ++k) add_numbered(r, k);  // keeps 3, 4, 2 in slots 0, 1, 2
  EXPECT_EQ(r.size(), 3);
  EXPECT_EQ(r.inserted(), 5);
  Batch b(2, 1, 64);
  common::Rng rng(1);
  r.sample(rng, b);
  for (int j = 0; j < b.size(); ++j) {
    const int k = static_cast<int>(b.obs(0, j));
    EXPECT_TRUE(k == 2 || k == 3 || k == 4) << k;
    EXPECT_EQ(b.obs(1, j), float(k));
    EXPECT_EQ(b.action(0, j), float(-k));
    EXPECT_EQ(b.next_obs(0, j), float(k + 1));
    EXPECT_EQ(b.reward[j], float(10 * k));
    EXPECT_EQ(b.discount[j], k % 2 ? 0.0f : 0.99f);
    EXPECT_EQ(b.weight[j], 1.0f);
  }
}

TEST(Replay, UniformSamplingPassesChiSquare) {
  ReplayOptions o;
  o.capacity = 20;
  ReplayBuffer r(1, 1, o);
  for (int k = 0; k < 20; ++k) add_numbered(r, k);
  std::vector<double> count(20, 0.0);
  Batch b(1, 1, 100);
  common::Rng rng(42);
  for (int i = 0; i < 200; ++i) {
    r.sample(rng, b);
    for (int j = 0; j < b.size(); ++j) count[static_cast<std::size_t>(b.obs(0, j))] += 1;
  }
  double chi2 = 0;
  for (double c : count) chi2 += (c - 1000.0) * (c - 1000.0) / 1000.0;
  // 19 degrees of freedom: P(chi2 > 43.82) = 0.001 for a uniform sampler.
  EXPECT_LT(chi2, 43.82);
  EXPECT_DOUBLE_EQ(r.probability(3), 0.05);
}

TEST(Replay, PrioritisedSamplingIsProportional) {
  ReplayOptions o;
  o.capacity = 4;
  o.prioritized = true;
  o.alpha = 1.0;
  o.beta = 1.0;
  o.priority_epsilon = 1e-9;
  ReplayBuffer r(1, 1, o);
  for (int k = 0; k < 4; ++k) add_numbered(r, k);
  EXPECT_DOUBLE_EQ(r.probability(2), 0.25);  // new ones at max priority
  std::vector<std::int64_t> idx = {0, 1, 2, 3};
  std::vector<float> td = {1.0f, -2.0f, 3.0f, -4.0f};
  r.update_priorities(idx, td.data(), 4);
  EXPECT_NEAR(r.probability(0), 0.1, 1e-9);
  EXPECT_NEAR(r.probability(3), 0.4, 1e-9);

  std::vector<double> count(4, 0.0);
  Batch b(1, 1, 50);
  common::Rng rng(9);
  for (int i = 0; i < 400; ++i) {
    r.sample(rng, b);
    float wmax = 0;
    for (int j = 0; j < b.size(); ++j) {
      const int k = static_cast<int>(b.obs(0, j));
      count[static_cast<std::size_t>(k)] += 1;
      wmax = std::max(wmax, b.weight[j]);
    }
    EXPECT_FLOAT_EQ(wmax, 1.0f);
    // beta = 1: w = 1/(N P), so weights are inversely proportional to priority.
    const int k0 = static_cast<int>(b.obs(0, 0));
    for (int j = 1; j < b.size(); ++j) {
      const int kj = static_cast<int>(b.obs(0, j));
      EXPECT_NEAR(b.weight[j] / b.weight[0], float(k0 + 1) / float(kj + 1), 1e-5);
    }
  }
  double chi2 = 0;
  for (int k = 0; k < 4; ++k) {
    const double e = 20000.0 * (k + 1) / 10.0;
    chi2 += (count[static_cast<std::size_t>(k)] - e) * (count[static_cast<std::size_t>(k)] - e) / e;
  }
  // Stratified draws are closer to proportional than i.i.d. ones; 3 dof: P(chi2 > 16.27) = 0.001.
  EXPECT_LT(chi2, 16.27);
}

TEST(Replay, RejectsBadInput) {
  ReplayOptions o;
  o.capacity = 4;
  ReplayBuffer r(2, 1, o);
  std::vector<float> s = {0, std::numeric_limits<float>::quiet_NaN()}, a = {0}, s2 = {0, 0};
  EXPECT_THROW(r.add(s.data(), a.data(), 0, s2.data(), 1.0f), std::invalid_argument);
  s[1] = 0;
  EXPECT_THROW(r.add(s.data(), a.data(), 0, s2.data(), 1.5f), std::invalid_argument);
  Batch b(2, 1, 4);
  common::Rng rng(1);
  EXPECT_THROW(r.sample(rng, b), std::logic_error);
  o.capacity = 0;
  EXPECT_THROW(ReplayBuffer(2, 1, o), std::invalid_argument);
}

TEST(Normalizer, WelfordAndChanMergeMatchTwoPass) {
  common::Rng rng(4);
  Eigen::MatrixXf x(3, 1000);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.normal(5.0, 2.0));
  RunningNormalizer all(3), a(3), b(3);
  all.update(x);
  a.update(x.leftCols(300));
  b.update(x.rightCols(700));
  a.merge(b);
  const Eigen::MatrixXd xd = x.cast<double>();
  const Eigen::VectorXd mean = xd.rowwise().mean();
  const Eigen::VectorXd var = (xd.colwise() - mean).rowwise().squaredNorm() / 1000.0;
  EXPECT_TRUE(all.mean().isApprox(mean, 1e-12));
  EXPECT_TRUE(all.variance().isApprox(var, 1e-10));
  EXPECT_TRUE(a.mean().isApprox(mean, 1e-12));
  EXPECT_TRUE(a.variance().isApprox(var, 1e-10));
  EXPECT_EQ(a.count(), 1000);
  const policy::NormalizerState st = all.export_state();
  EXPECT_NEAR(st.stddev[1], std::sqrt(var[1]), 1e-5);
  Eigen::MatrixXf y(3, 1);
  y << float(mean[0]), 1e6f, -1e6f;
  all.normalize(y);
  EXPECT_NEAR(y(0, 0), 0.0f, 1e-5f);
  EXPECT_FLOAT_EQ(y(1, 0), 5.0f);  // clipped
  EXPECT_FLOAT_EQ(y(2, 0), -5.0f);
  EXPECT_THROW(all.update(Eigen::MatrixXf::Zero(2, 1)), std::invalid_argument);
}

// A wild start (spread 1000) followed by calm data (spread 1): without a
// window the wild start sets the scale for ever; with a window of 2 000
// samples the statistics follow the calm data after a few windows. Below the
// window nothing changes, and Chan merges respect the cap too.
TEST(Normalizer, WindowForgetsAWildStart) {
  common::Rng rng(8);
  Eigen::MatrixXf wild(1, 5000), calm(1, 50000);
  for (int i = 0; i < wild.size(); ++i) wild.data()[i] = static_cast<float>(rng.normal(0, 1000));
  for (int i = 0; i < calm.size(); ++i) calm.data()[i] = static_cast<float>(rng.normal(3, 1));
  RunningNormalizer forever(1), windowed(1, 5.0, 1e-4, 2000);
  for (RunningNormalizer* n : {&forever, &windowed}) {
    n->update(wild);
    n->update(calm);
  }
  EXPECT_GT(std::sqrt(forever.variance()[0]), 100.0);
  EXPECT_NEAR(std::sqrt(windowed.variance()[0]), 1.0, 0.1);
  EXPECT_NEAR(windowed.mean()[0], 3.0, 0.1);
  EXPECT_EQ(windowed.count(), 2000);

  RunningNormalizer small(1, 5.0, 1e-4, 2000), plain(1);
  small.update(calm.leftCols(1500));
  plain.update(calm.leftCols(1500));
  EXPECT_EQ(small.mean(), plain.mean());  // under the window: the exact running statistics
  EXPECT_EQ(small.m2(), plain.m2());
  RunningNormalizer other(1);
  other.update(calm.rightCols(3000));
  small.merge(other);
  EXPECT_EQ(small.count(), 2000);
  EXPECT_NEAR(std::sqrt(small.variance()[0]), 1.0, 0.1);
  EXPECT_THROW(RunningNormalizer(1, 5.0, 1e-4, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::learner
