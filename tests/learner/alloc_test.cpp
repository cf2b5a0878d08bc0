// Steady-state updates must not allocate (the project's rule for hot paths: docs/performance.md).
// Counts operator new calls in this test binary while a flag is set.
#include <freefloat/learner/ddpg.hpp>
#include <freefloat/learner/replay.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

// These replacements count allocations and pair malloc with free; GCC 12
// cannot see that pairing through gtest's inlined `new TestClass` and warns
// (-Wmismatched-new-delete, a known false positive for replaced operators).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace freefloat::learner {
namespace {

TEST(Allocation, UpdatesDoNotAllocateInSteadyState) {
  {  // the counter itself works
    allocations = 0;
    counting = true;
    auto* probe = new std::vector<int>(3);
    counting = false;
    delete probe;
    EXPECT_EQ(allocations.load(), 2);
  }
  for (int threads : {1, 2}) {
    for (bool td3 : {false, true}) {
      SCOPED_TRACE("threads " + std::to_string(threads) + " td3 " + std::to_string(td3));
      LearnerOptions o;
      o.hidden = {64, 48};
      o.batch_size = 32;
      o.threads = threads;
      o.algorithm = td3 ? Algorithm::kTd3 : Algorithm::kDdpg;
      o.prioritized_replay = td3;
      o.grad_clip_norm = 1.0;
      ReplayOptions ro;
      ro.capacity = 200;
      ro.prioritized = td3;
      ReplayBuffer r(7, 3, ro);
      float s[7] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f}, a[3] = {0.1f, -0.2f, 0.3f};
      for (int i = 0; i < 200; ++i) {
        s[0] = float(i) / 200;
        r.add(s, a, float(i % 7), s, 0.99f);
      }
      // TD3 runs with rate feedback on, DDPG without: both paths are covered.
      if (td3) o.joint_rate_feedback = {0.5, 0.25, 1.0};
      Ddpg d(7, 3, o, td3 ? std::vector<int>{4, 5, 6} : std::vector<int>{});
      for (int i = 0; i < 3; ++i) d.update_from(r);  // warm-up
      allocations = 0;
      counting = true;
      for (int i = 0; i < 10; ++i) d.update_from(r);
      float act[3];
      d.act(s, act);
      counting = false;
      EXPECT_EQ(allocations.load(), 0) << "threads " << threads << " td3 " << td3;
    }
  }
}

}  // namespace
}  // namespace freefloat::learner
