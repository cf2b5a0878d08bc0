// Env: Gymnasium-shaped API, truncation, success, observation layout, noise.
#include "freefloat/envs/env.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/envs/noise.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>

#include "task_test_util.hpp"

namespace freefloat::envs {
namespace {

using test_support::with;

TEST(Env, TruncatesAt400StepsNotTerminates) {
  Env env(load_scenario("reach"));
  Eigen::VectorXf obs(env.observation_size());
  StepInfo info;
  env.reset(3, obs, info);
  const Eigen::VectorXf zero = Eigen::VectorXf::Zero(env.action_size());
  int steps = 0;
  while (true) {
    env.step(zero, obs, info);
    ++steps;
    ASSERT_FALSE(info.terminated);
    if (info.truncated) break;
    ASSERT_LT(steps, 400);
  }
  EXPECT_EQ(steps, 400);
  EXPECT_EQ(info.step, 400);
  EXPECT_THROW(env.step(zero, obs, info), std::logic_error);
  env.reset(4, obs, info);  // a new episode starts cleanly
  EXPECT_EQ(info.step, 0);
  EXPECT_FALSE(info.truncated);
}

TEST(Env, EpisodeLengthIsConfigurable) {
  Env env(with("reach3", "episode_steps: 7"));
  auto r = env.reset(1);
  int steps = 0;
  Env::Step s;
  do {
    s = env.step(Eigen::VectorXf::Constant(env.action_size(), 0.3f));
    ++steps;
  } while (!s.truncated && !s.terminated);
  EXPECT_EQ(steps, 7);
  EXPECT_TRUE(s.truncated);
}

TEST(Env, SuccessFlagAsSpecSection6) {
  // Target exactly at the home EE pose: d = 0, ϑ = 0 -> success and both bonuses.
  Env env(with("reach", "target: {position: [0, 0, 2.725], orientation: [1, 0, 0, 0]}"));
  auto r = env.reset(0);
  EXPECT_NEAR(r.info.terms.d, 0.0, 1e-9);
  auto s = env.step(Eigen::VectorXf::Zero(6));
  EXPECT_TRUE(s.info.terms.success);
  EXPECT_TRUE(s.info.success_and_avoid);
  EXPECT_EQ(s.info.terms.position_bonus, 1.0);
  EXPECT_EQ(s.info.terms.orientation_bonus, 2.0);
  // Right place, wrong attitude (90°, ϑ0 = 15°): no success.
  Env turned(with("reach", "target: {position: [0, 0, 2.725], orientation: [0.707, 0, 0.707, 0]}"));
  turned.reset(0);
  s = turned.step(Eigen::VectorXf::Zero(6));
  EXPECT_FALSE(s.info.terms.success);
  EXPECT_NEAR(s.info.terms.theta, M_PI / 2, 1e-3);
  // The 3-DOF cases judge d only.
  Env three(with("reach3", "target: {position: [0, 0, 2.325], orientation: [0.707, 0, 0.707, 0]}"));
  three.reset(0);
  s = three.step(Eigen::VectorXf::Zero(3));
  EXPECT_TRUE(s.info.terms.success);
  // The default reach target is far from home: no success at the start.
  Env far(load_scenario("reach"));
  far.reset(0);
  EXPECT_FALSE(far.step(Eigen::VectorXf::Zero(6)).info.terms.success);
}

TEST(Env, StartThatCanNeverBeValidIsAClearError) {
  // Obstacle on link 6's home CoM, home start, no redraws allowed.
  const std::string o = "obstacle: {position: [0, 0, 2.625]}\nmax_redraws: 0\n";
  Env env(with("obstacle", o));
  EXPECT_THROW(env.reset(0), std::runtime_error);
}

TEST(Env, TerminationIsConfigurable) {
  // Obstacle beside link 6 (outside d_ob at home); full torque swings the arm into it.
  const std::string o = "obstacle: {position: [0.45, 0, 2.5]}\n";
  for (const bool terminate : {false, true}) {
    Env env(with("obstacle", o + (terminate ? "terminate_on: {obstacle_collision: true}" : "")));
    env.reset(0);
    Env::Step s;
    bool contact = false;
    for (int k = 0; k < 400 && !s.terminated && !s.truncated; ++k) {
      Eigen::VectorXf a = Eigen::VectorXf::Zero(6);
      a[1] = 1.0f;  // J2 pitch towards +x
      s = env.step(a);
      contact = contact || s.info.terms.obstacle_flag;
    }
    ASSERT_TRUE(contact);
    EXPECT_TRUE(s.info.obstacle_contact_in_episode);
    EXPECT_EQ(s.terminated, terminate);
    EXPECT_EQ(s.truncated, !terminate);
    if (terminate) {
      EXPECT_TRUE(s.info.terms.obstacle_flag);
    }
  }
}

TEST(Env, NaNActionIsAnErrorAndOutOfRangeIsClamped) {
  Env env(load_scenario("reach"));
  env.reset(0);
  Eigen::VectorXf a = Eigen::VectorXf::Zero(6);
  a[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(env.step(a), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::VectorXf::Zero(5)), std::invalid_argument);
  a.setZero();
  a[0] = 3.0f;
  a[4] = -1.5f;
  a[5] = 1.0f;  // on the bound: not clamped
  auto s = env.step(a);
  EXPECT_EQ(s.info.clamped_actions, 2);
  // Clamped to +1 = 6 N·m on J1: same motion as action 1.
  Env twin(load_scenario("reach"));
  twin.reset(0);
  Eigen::VectorXf b = Eigen::VectorXf::Zero(6);
  b[0] = 1.0f;
  b[4] = -1.0f;
  b[5] = 1.0f;
  auto t = twin.step(b);
  EXPECT_EQ(t.info.clamped_actions, 0);
  EXPECT_EQ(s.obs, t.obs);
}

TEST(Env, ObservationLayoutMatchesDocs) {
  const Env env(load_scenario("random-all"));
  const ObservationLayout& layout = env.observation_layout();
  EXPECT_EQ(env.observation_size(), 46);
  EXPECT_EQ(Env(load_scenario("reach")).observation_size(), 43);
  EXPECT_EQ(Env(load_scenario("reach3")).observation_size(), 37);
  // docs/observation.md tabulates the 6-DOF layout with obstacle:
  // "| index | name | units | noisy | meaning |".
  std::ifstream doc(std::string(FREEFLOAT_SOURCE_DIR) + "/docs/observation.md");
  ASSERT_TRUE(doc) << "docs/observation.md missing";
  const std::regex row(R"(^\|\s*(\d+)\s*\|\s*`([a-z_0-9]+)`\s*\|\s*([^|]+?)\s*\|\s*(yes|no)\s*\|)");
  std::string line;
  int rows = 0;
  while (std::getline(doc, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    const int index = std::stoi(m[1]);
    ASSERT_EQ(index, rows) << line;
    ASSERT_LT(index, layout.size()) << line;
    const ObservationEntry& e = layout.entries[static_cast<std::size_t>(index)];
    EXPECT_EQ(m[2].str(), e.name) << line;
    EXPECT_EQ(m[3].str(), e.units) << line;
    EXPECT_EQ(m[4].str() == "yes", e.noisy) << line;
    ++rows;
  }
  EXPECT_EQ(rows, layout.size());
}

TEST(Env, ObservationContentAndQuaternionSign) {
  Env env(load_scenario("obstacle"));
  const auto& L = env.observation_layout();
  auto r = env.reset(0);
  const auto& o = r.obs;
  EXPECT_NEAR(o[L.index("ee_z")], 2.725, 1e-5);
  EXPECT_NEAR(o[L.index("ee_qw")], 1.0, 1e-6);
  EXPECT_NEAR(o[L.index("target_x")], 0.8, 1e-6);
  EXPECT_NEAR(o[L.index("target_z")], 1.6, 1e-6);
  EXPECT_NEAR(o[L.index("obstacle_x")], 1.5, 1e-6);
  EXPECT_NEAR(o[L.index("rel_z")], 1.6 - 2.725, 1e-5);
  EXPECT_NEAR(o[L.index("d")], std::hypot(0.8, 1.6 - 2.725), 1e-5);
  EXPECT_NEAR(o[L.index("theta")], M_PI / 2, 1e-3);
  // Target given as -q in a file: observed with w >= 0.
  Env neg(with("reach", "target: {orientation: [-0.707, 0, -0.707, 0]}"));
  auto n = neg.reset(0);
  EXPECT_GT(n.obs[L.index("target_qw")], 0.0f);
  EXPECT_NEAR(n.obs[L.index("target_qy")], std::sqrt(0.5), 1e-6);
  for (int k = 0; k < 50; ++k) {
    auto s = env.step(Eigen::VectorXf::Constant(6, 1.0f));
    EXPECT_GE(s.obs[L.index("target_qw")], 0.0f);
    const Eigen::Vector4d ee(s.obs[L.index("ee_qw")], s.obs[L.index("ee_qx")],
                             s.obs[L.index("ee_qy")], s.obs[L.index("ee_qz")]);
    const Eigen::Vector4d target(s.obs[L.index("target_qw")], s.obs[L.index("target_qx")],
                                 s.obs[L.index("target_qy")], s.obs[L.index("target_qz")]);
    EXPECT_GE(ee.dot(target), 0.0) << "EE quaternion outside the target's hemisphere, step " << k;
  }
}

// The EE quaternion is continuous where the EE passes 180 degrees from home
// (a w >= 0 rule flips all four entries there): the arm reaching out along
// +x with the wrist pitched down to 170 degrees about y, the wrist pitching
// on through 180 degrees, 90 degrees or more from the target
// (0.707, 0, 0.707, 0) all the way.
TEST(Env, EeQuaternionIsContinuousThroughHalfATurnFromHome) {
  Env env(with("reach", "joints: {q_deg: [0, 90, 0, 0, 80, 0]}"));
  const auto& L = env.observation_layout();
  const auto ee_of = [&](const Eigen::VectorXf& o) {
    return Eigen::Vector4d(o[L.index("ee_qw")], o[L.index("ee_qx")], o[L.index("ee_qy")],
                           o[L.index("ee_qz")]);
  };
  Eigen::Vector4d previous = ee_of(env.reset(0).obs);
  bool negative_w = false, positive_w = false;
  Eigen::VectorXf action = Eigen::VectorXf::Zero(6);
  action[5] = 0.05f;  // J6: pitch on, ~2 rad/s^2
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector4d ee = ee_of(env.step(action).obs);
    ASSERT_LT((ee - previous).norm(), 0.1) << "jump at step " << k;
    negative_w |= ee[0] < -0.01;
    positive_w |= ee[0] > 0.01;
    previous = ee;
  }
  EXPECT_TRUE(negative_w && positive_w) << "the EE never passed 180 degrees from home";
}

// With the sin/cos features on, the angles themselves are wrapped into
// (-pi, pi]; without them they are the unwrapped angles.
TEST(Env, JointAnglesAreWrappedWhenSinCosFeaturesAreOn) {
  const std::string start = "joints: {q_deg: [200, 0, 0, 0, 0, 500]}\n";
  Env plain(with("reach", start));
  Env rich(with("reach", start + "observation: {joint_sincos: true}\n"));
  const auto a = plain.reset(0).obs;
  const auto b = rich.reset(0).obs;
  const auto& L = rich.observation_layout();
  EXPECT_NEAR(a[L.index("q1")], 200.0 * M_PI / 180.0, 1e-5);
  EXPECT_NEAR(b[L.index("q1")], -160.0 * M_PI / 180.0, 1e-5);
  EXPECT_NEAR(a[L.index("q6")], 500.0 * M_PI / 180.0, 1e-5);
  EXPECT_NEAR(b[L.index("q6")], 140.0 * M_PI / 180.0, 1e-5);
  EXPECT_NEAR(b[L.index("sin_q1")], std::sin(200.0 * M_PI / 180.0), 1e-6);
  EXPECT_NEAR(b[L.index("cos_q6")], std::cos(140.0 * M_PI / 180.0), 1e-6);
}

TEST(Env, LearningFeaturesAreAppendedAndConsistent) {
  const ScenarioConfig plain = load_scenario("random-joints");
  const ScenarioConfig rich =
      with("random-joints", "observation: {joint_sincos: true, orientation_error: true}");
  Env a(plain);
  Env b(rich);
  const auto& L = b.observation_layout();
  ASSERT_EQ(b.observation_size(), a.observation_size() + 2 * 6 + 3);
  // The dissertation-style entries keep their indices.
  for (int i = 0; i < a.observation_size(); ++i) {
    EXPECT_EQ(a.observation_layout().entries[static_cast<std::size_t>(i)].name,
              L.entries[static_cast<std::size_t>(i)].name);
  }
  b.reset(7);
  a.reset(7);
  for (int k = 0; k < 40; ++k) {
    const auto sa = a.step(Eigen::VectorXf::Constant(6, 0.7f));
    const auto sb = b.step(Eigen::VectorXf::Constant(6, 0.7f));
    // Bit-identical, but for the joint angles: wrapped into (-pi, pi] with
    // the sin/cos features on.
    for (int i = 0; i < a.observation_size(); ++i) {
      if (i < 6) {
        ASSERT_NEAR(std::remainder(sa.obs[i], 2.0 * M_PI), sb.obs[i], 1e-5) << i;
      } else {
        ASSERT_EQ(sa.obs[i], sb.obs[i]) << i;
      }
    }
    for (int j = 1; j <= 6; ++j) {
      const double q = sb.obs[L.index("q" + std::to_string(j))];
      EXPECT_NEAR(sb.obs[L.index("sin_q" + std::to_string(j))], std::sin(q), 1e-5);
      EXPECT_NEAR(sb.obs[L.index("cos_q" + std::to_string(j))], std::cos(q), 1e-5);
    }
    // |ϑ-vector| = ϑ, and rotating the EE quaternion by it gives the target's.
    const Eigen::Vector3d v(sb.obs[L.index("theta_vx")], sb.obs[L.index("theta_vy")],
                            sb.obs[L.index("theta_vz")]);
    EXPECT_NEAR(v.norm(), sb.obs[L.index("theta")], 1e-5);
    const Eigen::Quaterniond ee(sb.obs[L.index("ee_qw")], sb.obs[L.index("ee_qx")],
                                sb.obs[L.index("ee_qy")], sb.obs[L.index("ee_qz")]);
    const Eigen::Quaterniond target(sb.obs[L.index("target_qw")], sb.obs[L.index("target_qx")],
                                    sb.obs[L.index("target_qy")], sb.obs[L.index("target_qz")]);
    const Eigen::Quaterniond turned =
        Eigen::Quaterniond(Eigen::AngleAxisd(v.norm(), v.normalized())) * ee.normalized();
    EXPECT_NEAR(std::abs(turned.dot(target.normalized())), 1.0, 1e-4);
  }
  EXPECT_THROW(with("reach", "observation: {joint_sin: true}"), common::ConfigError);
}

// The change terms are potential-based shaping F = g*Phi(s') - Phi(s) with
// Phi = -(k_dd*d + k_dtheta*theta_deg): over an episode their discounted sum
// telescopes to g^T*Phi(s_T) - Phi(s_0), whatever the policy did.
TEST(Env, ChangeTermsArePotentialBasedShaping) {
  constexpr double kDd = 2.0, kDtheta = 0.01, kGamma = 0.99;
  Env env(with("reach", "reward: {k_dd: 2, k_dtheta: 0.01, shaping_gamma: 0.99}"));
  const auto phi = [&](const StepInfo& i) {
    return -(kDd * i.terms.d + kDtheta * i.terms.theta * 180.0 / M_PI);
  };
  const double phi0 = phi(env.reset(3).info);
  double shaped = 0.0, discount = 1.0, phi_t = phi0;
  int orientation_steps = 0;
  for (int k = 0; k < 120; ++k) {
    Eigen::VectorXf a(6);
    for (int j = 0; j < 6; ++j) a[j] = 0.9f * static_cast<float>(std::sin(0.07 * k + j));
    const auto s = env.step(a);
    shaped += discount * (s.info.terms.distance_change + s.info.terms.orientation_change);
    orientation_steps += s.info.terms.orientation_change != 0.0;
    discount *= kGamma;
    phi_t = phi(s.info);
  }
  EXPECT_NEAR(shaped, discount * phi_t - phi0, 1e-9 * (1.0 + std::abs(phi0)));
  EXPECT_GT(orientation_steps, 100);
  EXPECT_THROW(with("reach", "reward: {shaping_gamma: 1.5}"), common::ConfigError);
  EXPECT_THROW(with("reach", "reward: {k_dtheta: -1}"), common::ConfigError);
}

TEST(Env, LearningFeaturesAreRecoveredFromARecordedLayout) {
  for (const bool sincos : {false, true}) {
    for (const bool error : {false, true}) {
      const ObservationOptions o{sincos, error};
      EXPECT_EQ(observation_options_of(make_observation_layout(6, true, o).names()), o);
      EXPECT_EQ(observation_options_of(make_observation_layout(3, false, o).names()), o);
    }
  }
}

TEST(Env, SameSeedSameEpisode) {
  Env a(with("random-all", "noise: {kind: gaussian}"));
  Env b(with("random-all", "noise: {kind: gaussian}"));
  auto ra = a.reset(99);
  b.reset(5);
  auto rb = b.reset(99);
  EXPECT_EQ(ra.obs, rb.obs);
  for (int k = 0; k < 20; ++k) {
    const Eigen::VectorXf act = Eigen::VectorXf::Constant(6, (k % 3 - 1) * 0.7f);
    auto sa = a.step(act);
    auto sb = b.step(act);
    ASSERT_EQ(sa.obs, sb.obs);
    ASSERT_EQ(sa.reward, sb.reward);
  }
}

TEST(Noise, FactorMeanAndSpread) {
  // n ~ N(0, 0.1²): 200 000 draws give mean within 5σ/√N ≈ 0.0011 and the
  // sample σ within 1 % of 0.1; U(-0.1, 0.1): σ = 0.1/√3, bounded by ±0.1.
  common::Rng rng(2024);
  for (const NoiseKind kind : {NoiseKind::kGaussian, NoiseKind::kUniform}) {
    const NoiseConfig c{kind, 0.1};
    const int n = 200000;
    double sum = 0;
    double sum_sq = 0;
    double lo = 10;
    double hi = -10;
    for (int i = 0; i < n; ++i) {
      const double f = noise_factor(c, rng) - 1.0;
      sum += f;
      sum_sq += f * f;
      lo = std::min(lo, f);
      hi = std::max(hi, f);
    }
    const double mean = sum / n;
    const double sd = std::sqrt(sum_sq / n - mean * mean);
    const double expected_sd = kind == NoiseKind::kGaussian ? 0.1 : 0.1 / std::sqrt(3.0);
    EXPECT_NEAR(mean, 0.0, 5 * expected_sd / std::sqrt(n));
    EXPECT_NEAR(sd, expected_sd, 0.01 * expected_sd);
    if (kind == NoiseKind::kUniform) {
      EXPECT_GE(lo, -0.1);
      EXPECT_LT(hi, 0.1);
      EXPECT_LT(lo, -0.099);
      EXPECT_GT(hi, 0.099);
    } else {
      EXPECT_LT(lo, -0.4);  // tails exist
    }
  }
  common::Rng none_rng(1);
  EXPECT_EQ(noise_factor({NoiseKind::kNone, 0.1}, none_rng), 1.0);
}

TEST(Noise, ObservedSignalsNoisyRewardUntouched) {
  const std::string scen = "random-all";
  Env clean(load_scenario(scen));
  Env noisy(with(scen, "noise: {kind: gaussian, scale: 0.1}"));
  const auto& L = clean.observation_layout();
  auto rc = clean.reset(17);
  auto rn = noisy.reset(17);
  const int d = L.index("d");
  const int tx = L.index("target_x");
  double ratio_sum = 0;
  double ratio_sq = 0;
  int count = 0;
  for (int k = 0; k < 400; ++k) {
    const Eigen::VectorXf act = Eigen::VectorXf::Constant(6, std::sin(0.05f * k));
    auto sc = clean.step(act);
    auto sn = noisy.step(act);
    // The reward and the true state are the same with or without noise.
    ASSERT_EQ(sc.reward, sn.reward) << k;
    ASSERT_EQ(sc.info.terms.d, sn.info.terms.d);
    for (int i = 0; i < L.size(); ++i) {
      if (!L.entries[static_cast<std::size_t>(i)].noisy) {
        ASSERT_EQ(sc.obs[i], sn.obs[i]) << L.entries[static_cast<std::size_t>(i)].name;
      }
    }
    for (int idx : {d, tx}) {
      const double r = sn.obs[idx] / sc.obs[idx] - 1.0;
      ratio_sum += r;
      ratio_sq += r * r;
      ++count;
    }
  }
  const double mean = ratio_sum / count;
  const double sd = std::sqrt(ratio_sq / count - mean * mean);
  // 800 samples: mean within 5·0.1/√800 ≈ 0.018, σ within 15 %.
  EXPECT_NEAR(mean, 0.0, 0.018);
  EXPECT_NEAR(sd, 0.1, 0.015);
}

}  // namespace
}  // namespace freefloat::envs
