// Runaway rates at the task level: the action stream that once aborted ODE
// (a `bench env --physics fast --envs 4` run), full-torque random
// policies at both presets, and a diverged episode ending truncated, flagged
// and counted.
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/env_pool.hpp"
#include "freefloat/envs/scenario.hpp"

#include "../actors/featherweight_model.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "runaway_policies.hpp"

namespace freefloat::envs {
namespace {

ScenarioConfig reach_with(const std::string& model, const std::string& physics) {
  ScenarioConfig s = load_scenario("reach");
  s.model = model;
  s.physics = physics;
  return s;
}

// The exact action stream of a `freefloat bench env --model ffsm6-roll-wrist
// --scenario reach --physics fast --envs 4 --seconds 5` that once aborted the
// process (`!bSafeNormalize4Fault` in dxNormalize4): a bank of 64 uniform
// draws from Rng(1), 20 warm-up steps, then the bank cycled from its start.
// Cycling repeats a non-zero mean torque, so the wrist roll of env 1 spins
// to ~900 rad/s within 400 steps; with fixed 4 substeps the guard would stop
// env 1 at step 103, env 0 at 208 and env 3 at 376, and ODE itself aborted
// around step 800. The adaptive substeps integrate through all of it.
TEST(EnvRunaway, CycledRandomActionsSpinTheRollWristAndRunThrough) {
  const ScenarioConfig s = reach_with("ffsm6-roll-wrist", "fast");
  EnvPool pool(s, {.num_envs = 4, .threads = 1, .seed = 1});
  constexpr int kBank = 64;
  std::vector<RowMatrixXf> bank;
  common::Rng rng(1);
  for (int b = 0; b < kBank; ++b) {
    RowMatrixXf a(pool.size(), pool.action_size());
    for (Eigen::Index i = 0; i < a.size(); ++i)
      a.data()[i] = static_cast<float>(rng.uniform(-1, 1));
    bank.push_back(std::move(a));
  }
  pool.reset();
  for (int w = 0; w < 20; ++w) pool.step(bank[static_cast<std::size_t>(w % kBank)]);
  int most_substeps = 0;
  for (int k = 0; k < 1000; ++k) {
    pool.step(bank[static_cast<std::size_t>(k % kBank)]);
    ASSERT_TRUE(pool.observations().allFinite()) << "step " << k;
    ASSERT_TRUE(pool.final_observations().allFinite()) << "step " << k;
    for (const StepInfo& info : pool.infos()) {
      most_substeps = std::max(most_substeps, info.physics_substeps);
    }
  }
  EXPECT_EQ(pool.diverged_episodes(), 0);
  EXPECT_GT(most_substeps, 20) << "the wrist spun up; the adaptive split must have engaged";
}

TEST(EnvRunaway, PresetSubstepsFollowTheModel) {
  EXPECT_EQ(Env(load_scenario("reach3")).physics_substeps(), 12);  // ffsm3: default_substeps
  EXPECT_EQ(Env(load_scenario("reach")).physics_substeps(), 10);   // ffsm6: default_substeps
  ScenarioConfig roll = load_scenario("reach");
  roll.model = "ffsm6-roll-wrist";
  EXPECT_EQ(Env(roll).physics_substeps(), 8);  // the preset's own
  ScenarioConfig fast3 = load_scenario("reach3");
  fast3.physics = "fast";
  EXPECT_EQ(Env(fast3).physics_substeps(), 4);
}

struct CliResult {
  int status;
  std::string output;
};

CliResult run_binary(const std::string& args) {
  const std::string log = ::testing::TempDir() + "/task_cli_" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".log";
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " " + args + " > " + log + " 2>&1";
  const int raw = std::system(cmd.c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, text.str()};
}

TEST(EnvRunaway, BenchEnvFastFourEnvsCompletesAndReportsDivergence) {
  const CliResult r =
      run_binary("bench env --model ffsm6 --scenario reach --physics fast --envs 4 --seconds 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("\"diverged_episodes\":0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"mean_physics_substeps\":"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\"physics_substeps\":4"), std::string::npos) << r.output;
}

TEST(EnvRunaway, BenchEnvReportsCpuTimeBesideWallClock) {
  const CliResult r = run_binary("bench env --scenario reach --envs 4 --threads 2 --seconds 0.5");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto number = [&](const std::string& key) {
    const auto at = r.output.find("\"" + key + "\":");
    if (at == std::string::npos) return -1.0;
    return std::stod(r.output.substr(at + key.size() + 3));
  };
  const double cpu = number("cpu_seconds"), cores = number("cpu_cores_used");
  EXPECT_GT(cpu, 0.0) << r.output;
  // Two worker threads can use at most two cores (plus rounding).
  EXPECT_GT(cores, 0.0) << r.output;
  EXPECT_LT(cores, 2.2) << r.output;
  EXPECT_NEAR(number("env_steps_per_cpu_s"), number("env_steps") / cpu, 1.0) << r.output;
}

// Every policy shape that spins the arm hardest within the limits, at both
// presets and on every built-in arm: no abort, finite observations, no
// divergence, momentum still near zero. Episodes are shortened here; the
// slow test runs many full ones.
TEST(EnvRunaway, FullTorquePoliciesAtBothPresetsOnEveryModel) {
  for (const char* model : {"ffsm6", "ffsm6-heavy-coupling", "ffsm6-roll-wrist",
                            "ffsm6-heavy-coupling-roll-wrist", "ffsm3"}) {
    for (const char* physics : {"default", "fast"}) {
      SCOPED_TRACE(std::string(model) + " / " + physics);
      ScenarioConfig s = reach_with(model, physics);
      if (std::string(model) == "ffsm3") s = load_scenario("reach3");
      s.physics = physics;
      s.episode_steps = 200;
      const testing_support::RunawayStats st = testing_support::run_runaway_policies(s, 2, 1, 7);
      EXPECT_EQ(st.diverged, 0);
      EXPECT_TRUE(st.all_finite);
      EXPECT_GT(st.episodes, 0);
      EXPECT_LT(st.max_linear_momentum, 1e-8);
      // |L| from rest, which is 0 in exact dynamics: at these rates (~190
      // rad/s of wrist pitch, whose link whirls its CoM round the hinge, or
      // thousands of rad/s of wrist roll) measured up to 0.68 (default) and
      // 2.0 (fast), against ~0.002 at moderate rates (docs/physics.md,
      // "Runaway rates").
      EXPECT_LT(st.max_angular_momentum, std::string(physics) == "fast" ? 2.5 : 0.75);
      std::printf("%s %s: peak joint rate %.0f rad/s, max substeps %d, |L| %.3g\n", model, physics,
                  st.max_joint_rate, st.max_substeps, st.max_angular_momentum);
    }
  }
}

// A wrist roll with a featherweight axial inertia (1e-6 kg·m²) gains
// 75 000 rad/s per control step at 3 N·m: beyond max_substeps at once. The
// episode must end there, truncated and flagged, be counted by the pool,
// and the next episode start normally.
TEST(EnvRunaway, DivergedEpisodeIsTruncatedFlaggedAndCounted) {
  const std::string path = freefloat::testing_support::write_featherweight_model(
      std::filesystem::path(::testing::TempDir()));
  const ScenarioConfig s = reach_with(path, "fast");

  Env env(s);
  Eigen::VectorXf obs(env.observation_size());
  StepInfo info;
  env.reset(3, obs, info);
  Eigen::VectorXf action = Eigen::VectorXf::Zero(env.action_size());
  action[5] = 1.0f;
  int steps = 0;
  while (!info.truncated && !info.terminated && steps < 50) {
    env.step(action, obs, info);
    ++steps;
  }
  ASSERT_TRUE(info.diverged) << "steps " << steps;
  EXPECT_TRUE(info.truncated);
  EXPECT_FALSE(info.terminated);
  EXPECT_LT(steps, 5);
  EXPECT_TRUE(obs.allFinite());
  EXPECT_TRUE(std::isfinite(info.reward));
  EXPECT_NE(env.divergence_message().find("feather"), std::string::npos)
      << env.divergence_message();
  EXPECT_THROW(env.step(action, obs, info), std::logic_error);
  env.reset(4, obs, info);
  EXPECT_FALSE(info.diverged);
  env.step(Eigen::VectorXf::Zero(env.action_size()), obs, info);
  EXPECT_FALSE(info.diverged);

  for (const int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    EnvPool pool(s, {.num_envs = 3, .threads = threads, .seed = 5});
    pool.reset();
    RowMatrixXf a = RowMatrixXf::Zero(3, 6);
    a(1, 5) = 1.0f;  // only env 1 spins its feather
    int flagged = 0;
    for (int k = 0; k < 20; ++k) {
      pool.step(a);
      ASSERT_TRUE(pool.observations().allFinite());
      for (int i = 0; i < 3; ++i) {
        if (pool.infos()[static_cast<std::size_t>(i)].diverged) {
          EXPECT_EQ(i, 1);
          EXPECT_TRUE(pool.truncated()[static_cast<std::size_t>(i)]);
          ++flagged;
        }
      }
    }
    EXPECT_GE(flagged, 1);
    EXPECT_EQ(pool.diverged_episodes(), flagged);
    EXPECT_EQ(pool.episodes_done(1), flagged);
    EXPECT_EQ(pool.episodes_done(0), 0);
  }
}

}  // namespace
}  // namespace freefloat::envs
