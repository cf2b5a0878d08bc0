#include <freefloat/learner/adam.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace freefloat::learner {
namespace {

TEST(Adam, MatchesHandComputedSteps) {
  AdamOptions o;
  o.learning_rate = 0.1;
  o.beta1 = 0.9;
  o.beta2 = 0.999;
  o.epsilon = 1e-8;
  BasicAdam<double> adam(2, o);
  std::vector<double> p = {1.0, -2.0};
  // Step 1, g = (0.5, -4): m = 0.1 g, v = 0.001 g^2; mhat = g, vhat = g^2,
  // so each parameter moves by lr * g/|g| = 0.1 against the gradient sign.
  std::vector<double> g = {0.5, -4.0};
  adam.begin_step();
  adam.apply(p.data(), g.data(), 0, 2);
  EXPECT_NEAR(p[0], 0.9, 1e-7);
  EXPECT_NEAR(p[1], -1.9, 1e-7);
  // Step 2, g = (1, 0): m0 = 0.9*0.05 + 0.1 = 0.145, v0 = 0.999*0.00025 + 0.001 = 0.00124975
  // mhat = 0.145/0.19, vhat = 0.00124975/0.001999.
  const std::vector<double> p1 = p;
  g = {1.0, 0.0};
  adam.begin_step();
  adam.apply(p.data(), g.data(), 0, 2);
  const double mhat = 0.145 / (1 - 0.81), vhat = 0.00124975 / (1 - 0.999 * 0.999);
  EXPECT_NEAR(p[0], p1[0] - 0.1 * mhat / (std::sqrt(vhat) + 1e-8), 1e-12);
  const double m1 = 0.9 * (0.1 * -4.0), v1 = 0.999 * (0.001 * 16.0);
  EXPECT_NEAR(p[1], p1[1] - 0.1 * (m1 / 0.19) / (std::sqrt(v1 / (1 - 0.998001)) + 1e-8), 1e-12);
}

TEST(Adam, FloatMatchesDoubleAndRangesAreIndependent) {
  AdamOptions o;
  BasicAdam<float> af(5, o), af_split(5, o);
  BasicAdam<double> ad(5, o);
  std::vector<float> pf(5, 0.5f), pf2(5, 0.5f);
  std::vector<double> pd(5, 0.5);
  for (int t = 0; t < 10; ++t) {
    std::vector<float> gf(5);
    std::vector<double> gd(5);
    for (int i = 0; i < 5; ++i) gd[i] = gf[i] = static_cast<float>(std::sin(t + i));
    af.begin_step();
    ad.begin_step();
    af_split.begin_step();
    af.apply(pf.data(), gf.data(), 0, 5);
    ad.apply(pd.data(), gd.data(), 0, 5);
    af_split.apply(pf2.data(), gf.data(), 0, 2);  // as two threads would
    af_split.apply(pf2.data(), gf.data(), 2, 5);
  }
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(pf[i], pd[i], 1e-5);
    EXPECT_EQ(pf[i], pf2[i]);
  }
}

TEST(Adam, GradScaleActsAsClipping) {
  AdamOptions o;
  o.beta1 = 0.0;
  o.beta2 = 0.0;  // plain sign-like step: lr * g / (|g| + eps)
  o.epsilon = 1.0;
  BasicAdam<double> a(1, o), b(1, o);
  std::vector<double> pa = {0.0}, pb = {0.0}, g = {4.0}, gh = {2.0};
  a.begin_step();
  b.begin_step();
  a.apply(pa.data(), g.data(), 0, 1, 0.5);
  b.apply(pb.data(), gh.data(), 0, 1);
  EXPECT_DOUBLE_EQ(pa[0], pb[0]);
  EXPECT_NEAR(pa[0], -1e-3 * 2.0 / 3.0, 1e-15);
}

TEST(Adam, RejectsBadOptions) {
  AdamOptions o;
  o.beta1 = 1.0;
  EXPECT_THROW(Adam(3, o), std::invalid_argument);
}

TEST(GradientClipping, Factor) {
  EXPECT_DOUBLE_EQ(clip_factor(25.0, 0.0), 1.0);   // off
  EXPECT_DOUBLE_EQ(clip_factor(25.0, 10.0), 1.0);  // norm 5 within 10
  EXPECT_DOUBLE_EQ(clip_factor(25.0, 2.0), 0.4);   // norm 5 -> 2
}

TEST(SoftUpdate, Exact) {
  std::vector<float> t = {1.0f, 2.0f, -4.0f}, o = {3.0f, 2.0f, 0.0f};
  soft_update(t.data(), o.data(), 0, 3, 0.25f);
  EXPECT_FLOAT_EQ(t[0], 1.5f);
  EXPECT_FLOAT_EQ(t[1], 2.0f);
  EXPECT_FLOAT_EQ(t[2], -3.0f);
  std::vector<double> td = {1.0}, od = {2.0};
  soft_update(td.data(), od.data(), 0, 1, 0.001);
  EXPECT_DOUBLE_EQ(td[0], 0.001 * 2.0 + 0.999 * 1.0);
  std::vector<float> t1 = {7.0f}, o1 = {9.0f};
  soft_update(t1.data(), o1.data(), 0, 1, 1.0f);  // tau 1: copy
  EXPECT_EQ(t1[0], 9.0f);
}

}  // namespace
}  // namespace freefloat::learner
