// EnvPool: seeding, auto-reset, thread-count independence, no allocation per step.
#include "freefloat/envs/env_pool.hpp"
#include "freefloat/common/random.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// Counts every heap allocation of this test executable (all threads), so a
// test can assert that a stretch of code allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// These replacements count allocations and pair malloc with free; GCC 12
// cannot see that pairing through gtest's inlined `new TestClass` and warns
// (-Wmismatched-new-delete, a known false positive for replaced operators).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace freefloat::envs {
namespace {

ScenarioConfig short_episodes(const std::string& name, int steps) {
  ScenarioConfig s = load_scenario(name);
  s.episode_steps = steps;
  return s;
}

RowMatrixXf random_actions(int rows, int cols, common::Rng& rng) {
  RowMatrixXf a(rows, cols);
  for (Eigen::Index i = 0; i < a.size(); ++i)
    a.data()[i] = static_cast<float>(rng.uniform(-1.2, 1.2));
  return a;
}

TEST(EnvPool, SeedsAndAutoReset) {
  const ScenarioConfig s = short_episodes("random-all", 5);
  EnvPool pool(s, {.num_envs = 3, .threads = 1, .seed = 11});
  pool.reset();
  // Env i, episode 0 is Env::reset(derive_seed(derive_seed(11, i), 0)).
  for (int i = 0; i < 3; ++i) {
    Env ref(s);
    auto r =
        ref.reset(common::derive_seed(common::derive_seed(11, static_cast<std::uint64_t>(i)), 0));
    EXPECT_EQ(Eigen::VectorXf(pool.observations().row(i).transpose()), r.obs);
  }
  EXPECT_NE(pool.observations().row(0), pool.observations().row(1));
  RowMatrixXf actions = RowMatrixXf::Zero(3, pool.action_size());
  for (int k = 0; k < 4; ++k) {
    pool.step(actions);
    EXPECT_EQ(pool.final_observations(), pool.observations());
    EXPECT_EQ(pool.truncated()[0], 0);
  }
  pool.step(actions);  // step 5: every episode truncates and auto-resets
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(pool.truncated()[static_cast<std::size_t>(i)], 1);
    EXPECT_EQ(pool.terminated()[static_cast<std::size_t>(i)], 0);
    EXPECT_EQ(pool.episodes_done(i), 1);
    EXPECT_EQ(pool.infos()[static_cast<std::size_t>(i)].step, 5);
    // The final observation is the 5th of episode 0 ...
    Env ref(s);
    ref.reset(common::derive_seed(common::derive_seed(11, static_cast<std::uint64_t>(i)), 0));
    Env::Step last;
    for (int k = 0; k < 5; ++k) last = ref.step(Eigen::VectorXf::Zero(6));
    EXPECT_EQ(Eigen::VectorXf(pool.final_observations().row(i).transpose()), last.obs);
    EXPECT_EQ(pool.rewards()[i], static_cast<float>(last.reward));
    // ... and the current one the first of episode 1.
    auto next =
        ref.reset(common::derive_seed(common::derive_seed(11, static_cast<std::uint64_t>(i)), 1));
    EXPECT_EQ(Eigen::VectorXf(pool.observations().row(i).transpose()), next.obs);
  }
  pool.step(actions);
  EXPECT_EQ(pool.truncated()[0], 0);
  EXPECT_EQ(pool.infos()[0].step, 1);
}

TEST(EnvPool, ThreadCountDoesNotChangeResults) {
  const ScenarioConfig s = short_episodes("random-joints-obstacle", 7);
  EnvPool one(s, {.num_envs = 5, .threads = 1, .seed = 3});
  EnvPool three(s, {.num_envs = 5, .threads = 3, .seed = 3});
  EXPECT_EQ(three.threads(), 3);
  one.reset();
  three.reset();
  common::Rng rng(8);
  for (int k = 0; k < 20; ++k) {
    const RowMatrixXf a = random_actions(5, 6, rng);
    one.step(a);
    three.step(a);
    ASSERT_EQ(one.observations(), three.observations()) << k;
    ASSERT_EQ(one.final_observations(), three.final_observations()) << k;
    ASSERT_EQ(one.rewards(), three.rewards()) << k;
    ASSERT_EQ(one.truncated(), three.truncated()) << k;
  }
}

TEST(EnvPool, BadActionsRejectedBeforeAnyEnvMoves) {
  EnvPool pool(load_scenario("reach"), {.num_envs = 2, .threads = 2, .seed = 1});
  pool.reset();
  RowMatrixXf a = RowMatrixXf::Zero(2, 6);
  a(1, 3) = std::numeric_limits<float>::quiet_NaN();
  const RowMatrixXf before = pool.observations();
  EXPECT_THROW(pool.step(a), std::invalid_argument);
  EXPECT_EQ(pool.observations(), before);
  EXPECT_EQ(pool.infos()[0].step, 0);
  EXPECT_THROW(pool.step(RowMatrixXf::Zero(3, 6)), std::invalid_argument);
  EXPECT_THROW(EnvPool(load_scenario("reach"), {.num_envs = 0}), std::invalid_argument);
}

TEST(EnvPool, NoAllocationPerStepIncludingAutoReset) {
  for (const int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    // Episodes of 3 steps: the measured stretch contains many auto-resets (and redraws).
    EnvPool pool(short_episodes("random-all", 3), {.num_envs = 4, .threads = threads, .seed = 5});
    common::Rng rng(1);
    std::vector<RowMatrixXf> bank;
    for (int b = 0; b < 8; ++b) bank.push_back(random_actions(4, 6, rng));
    pool.reset();
    for (int k = 0; k < 4; ++k) pool.step(bank[static_cast<std::size_t>(k % 8)]);  // warm-up
    const long before = g_allocations.load();
    for (int k = 0; k < 30; ++k) pool.step(bank[static_cast<std::size_t>(k % 8)]);
    const long after = g_allocations.load();
    EXPECT_EQ(after - before, 0) << "heap allocations in 30 pool steps";
    EXPECT_GE(pool.episodes_done(0), 10);
  }
}

TEST(Env, NoAllocationPerStep) {
  Env env(load_scenario("random-joints-obstacle"));
  Eigen::VectorXf obs(env.observation_size());
  const Eigen::VectorXf action = Eigen::VectorXf::Constant(6, 0.4f);
  StepInfo info;
  env.reset(1, obs, info);
  env.step(action, obs, info);
  const long before = g_allocations.load();
  for (int k = 0; k < 50; ++k) env.step(action, obs, info);
  env.reset(2, obs, info);
  EXPECT_EQ(g_allocations.load() - before, 0);
}

}  // namespace
}  // namespace freefloat::envs
