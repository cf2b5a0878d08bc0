// Finite-difference gradient checks of the trainable MLP (double precision).
#include <freefloat/common/random.hpp>
#include <freefloat/learner/mlp.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace freefloat::learner {
namespace {

using MatD = Eigen::MatrixXd;

// Loss L = sum_ij c_ij * out_ij, so dL/dout = c.
double loss_of(const Mlp<double>& net, const std::vector<double>& p, const MatD& x, const MatD& c) {
  MlpWorkspace<double> ws = net.make_workspace(static_cast<int>(x.cols()));
  ws.input() = x;
  net.forward(p.data(), ws, 0, static_cast<int>(x.cols()));
  return (ws.output().array() * c.array()).sum();
}

// Checks every parameter's analytic gradient against central differences.
void check_gradients(Activation out_act, int parts) {
  common::Rng rng(7);
  Mlp<double> net(5, {7, 6}, 3, Activation::kRelu, out_act);
  std::vector<double> p(static_cast<std::size_t>(net.param_count()));
  net.init_lillicrap(p.data(), rng, 0.5);  // a large last layer: tanh far from linear
  const int b = 9;
  MatD x(5, b), c(3, b);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(-1, 1);
  for (int i = 0; i < c.size(); ++i) c.data()[i] = rng.uniform(-1, 1);

  MlpWorkspace<double> ws = net.make_workspace(b);
  ws.input() = x;
  // Two column ranges, as two threads would do them.
  net.forward(p.data(), ws, 0, 4);
  net.forward(p.data(), ws, 4, b - 4);
  ws.output_grad() = c;
  net.backward(p.data(), ws, 0, 4, true);
  net.backward(p.data(), ws, 4, b - 4, true);
  std::vector<double> g(p.size(), -1.0);
  double sumsq = 0.0;
  for (int part = 0; part < parts; ++part)
    sumsq += net.weight_gradients(ws, b, g.data(), part, parts);

  const double h = 1e-6;
  double g2 = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::vector<double> pp = p, pm = p;
    pp[i] += h;
    pm[i] -= h;
    const double fd = (loss_of(net, pp, x, c) - loss_of(net, pm, x, c)) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "param " << i;
    g2 += g[i] * g[i];
  }
  EXPECT_NEAR(sumsq, g2, 1e-9 * g2);
  // Input gradient.
  for (int i = 0; i < x.size(); ++i) {
    MatD xp = x, xm = x;
    xp.data()[i] += h;
    xm.data()[i] -= h;
    const double fd = (loss_of(net, p, xp, c) - loss_of(net, p, xm, c)) / (2 * h);
    EXPECT_NEAR(ws.input_grad().data()[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "input " << i;
  }
}

TEST(MlpGradient, ActorShapeTanhOutputEveryLayer) { check_gradients(Activation::kTanh, 1); }
TEST(MlpGradient, CriticShapeLinearOutputEveryLayer) { check_gradients(Activation::kIdentity, 1); }
TEST(MlpGradient, RowSplitWeightGradientsMatch) { check_gradients(Activation::kIdentity, 3); }

// The DDPG actor gradient: d/dtheta_mu of J = -1/B sum Q(s, mu(s)), through dQ/da.
TEST(MlpGradient, ActorGradientThroughCritic) {
  common::Rng rng(11);
  const int od = 4, ad = 2, b = 6;
  Mlp<double> actor(od, {8, 5}, ad, Activation::kRelu, Activation::kTanh);
  Mlp<double> critic(od + ad, {8, 5}, 1, Activation::kRelu, Activation::kIdentity);
  std::vector<double> pa(static_cast<std::size_t>(actor.param_count()));
  std::vector<double> pc(static_cast<std::size_t>(critic.param_count()));
  actor.init_lillicrap(pa.data(), rng, 0.5);
  critic.init_lillicrap(pc.data(), rng, 0.5);
  MatD s(od, b);
  for (int i = 0; i < s.size(); ++i) s.data()[i] = rng.uniform(-1, 1);

  auto objective = [&](const std::vector<double>& theta) {
    MlpWorkspace<double> aw = actor.make_workspace(b), cw = critic.make_workspace(b);
    aw.input() = s;
    actor.forward(theta.data(), aw, 0, b);
    cw.input().topRows(od) = s;
    cw.input().bottomRows(ad) = aw.output();
    critic.forward(pc.data(), cw, 0, b);
    return -cw.output().sum() / b;
  };

  MlpWorkspace<double> aw = actor.make_workspace(b), cw = critic.make_workspace(b);
  aw.input() = s;
  actor.forward(pa.data(), aw, 0, b);
  cw.input().topRows(od) = s;
  cw.input().bottomRows(ad) = aw.output();
  critic.forward(pc.data(), cw, 0, b);
  cw.output_grad().setConstant(-1.0 / b);
  critic.backward(pc.data(), cw, 0, b, true);
  aw.output_grad() = cw.input_grad().bottomRows(ad);  // dJ/da
  actor.backward(pa.data(), aw, 0, b, false);
  std::vector<double> g(pa.size());
  actor.weight_gradients(aw, b, g.data(), 0, 1);

  const double h = 1e-6;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    std::vector<double> pp = pa, pm = pa;
    pp[i] += h;
    pm[i] -= h;
    const double fd = (objective(pp) - objective(pm)) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "actor param " << i;
  }
}

TEST(Mlp, LillicrapInitRanges) {
  common::Rng rng(3);
  Mlp<float> net(32, {400, 300}, 6, Activation::kRelu, Activation::kTanh);
  std::vector<float> p(static_cast<std::size_t>(net.param_count()));
  net.init_lillicrap(p.data(), rng, 3e-3);
  const auto& L = net.layers();
  ASSERT_EQ(L.size(), 3u);
  EXPECT_EQ(net.param_count(), 32 * 400 + 400 + 400 * 300 + 300 + 300 * 6 + 6);
  for (std::size_t l = 0; l < L.size(); ++l) {
    const double r = l + 1 == L.size() ? 3e-3 : 1.0 / std::sqrt(double(L[l].in));
    double maxabs = 0;
    for (std::int64_t i = L[l].weight_offset; i < L[l].bias_offset + L[l].out; ++i) {
      maxabs = std::max(maxabs, double(std::abs(p[static_cast<std::size_t>(i)])));
    }
    EXPECT_LE(maxabs, r);
    EXPECT_GT(maxabs, 0.95 * r);  // the range is used, not something narrower
  }
}

TEST(Mlp, ExportMatchesForward) {
  common::Rng rng(5);
  Mlp<float> net(3, {4}, 2, Activation::kRelu, Activation::kTanh);
  std::vector<float> p(static_cast<std::size_t>(net.param_count()));
  net.init_lillicrap(p.data(), rng, 0.5);
  const policy::NetworkWeights w = net.export_weights(p.data());
  ASSERT_EQ(w.layers.size(), 2u);
  EXPECT_EQ(w.input_size(), 3);
  EXPECT_EQ(w.output_size(), 2);
  EXPECT_EQ(w.layers[1].activation, Activation::kTanh);
  Eigen::VectorXf x(3);
  x << 0.3f, -0.7f, 0.9f;
  Eigen::VectorXf h = (w.layers[0].weight * x + w.layers[0].bias).cwiseMax(0.0f);
  Eigen::VectorXf y = (w.layers[1].weight * h + w.layers[1].bias).array().tanh().matrix();
  MlpWorkspace<float> ws = net.make_workspace(1);
  ws.input().col(0) = x;
  net.forward(p.data(), ws, 0, 1);
  EXPECT_TRUE(ws.output().col(0).isApprox(y, 1e-6f));
}

TEST(Mlp, RejectsBadSizes) {
  EXPECT_THROW(Mlp<float>(0, {4}, 2, Activation::kRelu, Activation::kTanh), std::invalid_argument);
  EXPECT_THROW(Mlp<float>(3, {4, -1}, 2, Activation::kRelu, Activation::kTanh),
               std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::learner
