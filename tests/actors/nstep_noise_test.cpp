#include <freefloat/actors/noise.hpp>
#include <freefloat/actors/nstep.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace freefloat::actors {
namespace {

struct Emitted {
  float obs0, reward, next0, discount;
};

std::vector<Emitted> run_episode(int n, int steps, bool terminated) {
  NStepAccumulator acc(1, 1, n, 0.5);
  std::vector<Emitted> out;
  for (int t = 0; t < steps; ++t) {
    const float s = float(t), a = 0.0f, s2 = float(t + 1);
    const bool last = t + 1 == steps;
    acc.push(&s, &a, float(1 << t), &s2, last && terminated, last && !terminated,
             [&](const NStepTransition& tr) {
               out.push_back({tr.obs[0], tr.reward, tr.next_obs[0], tr.discount});
             });
  }
  EXPECT_EQ(acc.pending(), 0);
  return out;
}

TEST(NStep, ReturnsAndBootstrapWithinEpisode) {
  // Rewards 1, 2, 4, 8, 16; gamma 0.5; n = 3; episode truncated after 5 steps.
  const auto tr = run_episode(3, 5, false);
  ASSERT_EQ(tr.size(), 5u);
  EXPECT_EQ(tr[0].obs0, 0);
  EXPECT_FLOAT_EQ(tr[0].reward, 1 + 0.5f * 2 + 0.25f * 4);
  EXPECT_EQ(tr[0].next0, 3);
  EXPECT_FLOAT_EQ(tr[0].discount, 0.125f);
  // Truncation: pending steps flushed with shorter horizons, still bootstrapped.
  EXPECT_EQ(tr[3].obs0, 3);
  EXPECT_FLOAT_EQ(tr[3].reward, 8 + 0.5f * 16);
  EXPECT_EQ(tr[3].next0, 5);
  EXPECT_FLOAT_EQ(tr[3].discount, 0.25f);
  EXPECT_FLOAT_EQ(tr[4].reward, 16);
  EXPECT_FLOAT_EQ(tr[4].discount, 0.5f);
}

TEST(NStep, TerminationCutsReturnAndBootstrap) {
  const auto tr = run_episode(3, 5, true);
  ASSERT_EQ(tr.size(), 5u);
  EXPECT_FLOAT_EQ(tr[2].reward, 4 + 0.5f * 8 + 0.25f * 16);
  EXPECT_FLOAT_EQ(tr[2].discount, 0.0f);  // s_5 terminal inside the 3 steps
  EXPECT_EQ(tr[2].next0, 5);
  EXPECT_FLOAT_EQ(tr[1].discount, 0.125f);  // its 3 steps end at s_4, not terminal
  EXPECT_FLOAT_EQ(tr[4].discount, 0.0f);
}

// Each transition carries the env steps of its own first step (a held
// decision's control steps), not of the steps its return sums.
TEST(NStep, EachTransitionCarriesTheEnvStepsOfItsFirstStep) {
  NStepAccumulator acc(1, 1, 3, 0.5);
  std::vector<int> steps;
  const int per_push[5] = {4, 4, 4, 4, 2};
  for (int t = 0; t < 5; ++t) {
    const float s = float(t), a = 0.0f, s2 = float(t + 1);
    acc.push(
        &s, &a, 1.0f, &s2, false, t == 4,
        [&](const NStepTransition& tr) { steps.push_back(tr.env_steps); }, per_push[t]);
  }
  EXPECT_EQ(steps, (std::vector<int>{4, 4, 4, 4, 2}));
  // Without the argument: one step each.
  const float s = 0, a = 0;
  int one = 0;
  acc.push(&s, &a, 1.0f, &s, true, false, [&](const NStepTransition& tr) { one = tr.env_steps; });
  EXPECT_EQ(one, 1);
}

TEST(NStep, OneStepIsPlainTransitions) {
  const auto tr = run_episode(1, 3, true);
  ASSERT_EQ(tr.size(), 3u);
  EXPECT_FLOAT_EQ(tr[0].reward, 1);
  EXPECT_FLOAT_EQ(tr[0].discount, 0.5f);
  EXPECT_FLOAT_EQ(tr[2].discount, 0.0f);
  EXPECT_THROW(NStepAccumulator(1, 1, 0, 0.9), std::invalid_argument);
}

TEST(Noise, SeededGaussianAndOrnsteinUhlenbeck) {
  GaussianNoise g1(2, 0.3, 17), g2(2, 0.3, 17), g3(2, 0.3, 18);
  float a[2], b[2], c[2];
  double sum2 = 0;
  bool differs = false;
  for (int i = 0; i < 5000; ++i) {
    g1.sample(a);
    g2.sample(b);
    g3.sample(c);
    EXPECT_EQ(a[0], b[0]);
    differs |= a[0] != c[0];
    sum2 += double(a[0]) * a[0] + double(a[1]) * a[1];
  }
  EXPECT_TRUE(differs);
  EXPECT_NEAR(std::sqrt(sum2 / 10000), 0.3, 0.01);
  // OU: stationary std = sigma / sqrt(2 theta) for small dt; here theta 0.15, dt 1e-2.
  OrnsteinUhlenbeckNoise ou(1, 0.15, 0.2, 1e-2, 5);
  float x;
  double s2 = 0;
  for (int i = 0; i < 200000; ++i) {
    ou.sample(&x);
    if (i >= 20000) s2 += double(x) * x;
  }
  EXPECT_NEAR(std::sqrt(s2 / 180000), 0.2 / std::sqrt(0.3), 0.06);
  ou.reset();
  ou.sample(&x);
  EXPECT_LT(std::abs(x), 0.2 * 0.1 * 5);  // one step from 0: sigma*sqrt(dt)*N
}

}  // namespace
}  // namespace freefloat::actors
