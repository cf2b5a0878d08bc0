#include "freefloat/learner/rate_limiter.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

namespace freefloat::learner {
namespace {

using namespace std::chrono_literals;

TEST(RateLimiter, RejectsOptionsThatCouldDeadlock) {
  EXPECT_THROW(RateLimiter({0.0, 10, 5}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({-1.0, 10, 5}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({NAN, 10, 5}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({1.0, 0, 5}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({1.0, 10, 0.5}), std::invalid_argument);  // < 1
  EXPECT_THROW(RateLimiter({4.0, 10, 3.0}), std::invalid_argument);  // < r
  try {
    RateLimiter({4.0, 10, 3.0});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("error_buffer = 3"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(RateLimiter({4.0, 10, 4.0}));
}

TEST(RateLimiter, NoUpdateBeforeMinSize) {
  RateLimiter l({1.0, 5, 2.0});
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(l.can_update());
    EXPECT_FALSE(l.try_update());
    EXPECT_TRUE(l.try_insert());
  }
  EXPECT_EQ(l.updates_available(), 0);
  EXPECT_TRUE(l.try_insert());  // the 5th
  EXPECT_TRUE(l.can_update());
  EXPECT_EQ(l.updates_available(), 2);  // e = 2 ahead of the ratio
}

TEST(RateLimiter, HoldsTheRatioWithinTheErrorBuffer) {
  const double r = 0.25;
  const std::int64_t m = 100;
  const double e = 8;
  RateLimiter l({r, m, e});
  std::int64_t inserts = 0, updates = 0;
  // A greedy learner: after every insert, update as long as allowed.
  for (int i = 0; i < 10000; ++i) {
    ASSERT_TRUE(l.try_insert());
    ++inserts;
    while (l.try_update()) ++updates;
    if (inserts >= m) {
      const double expected = static_cast<double>(inserts - m) * r;
      ASSERT_LE(std::abs(static_cast<double>(updates) - expected), e + 1) << "at insert " << i;
    }
  }
  EXPECT_EQ(l.counts().inserts, inserts);
  EXPECT_EQ(l.counts().updates, updates);
  // Exactly: U = floor(I*r - lo) where lo = m*r - e.
  EXPECT_EQ(updates, static_cast<std::int64_t>(std::floor(10000 * r - (m * r - e))));
}

TEST(RateLimiter, InsertsWaitWhenTheLearnerFallsBehind) {
  RateLimiter l({2.0, 1, 4.0});  // hi = 2 + 4 = 6: (I+1)*2 - U <= 6
  EXPECT_TRUE(l.try_insert());
  EXPECT_TRUE(l.try_insert());
  EXPECT_TRUE(l.try_insert());
  EXPECT_FALSE(l.can_insert());
  EXPECT_FALSE(l.try_insert());
  EXPECT_TRUE(l.try_update());
  EXPECT_FALSE(l.try_insert());  // 8 - 1 = 7 > 6
  EXPECT_TRUE(l.try_update());
  EXPECT_TRUE(l.try_insert());  // 8 - 2 = 6
}

TEST(RateLimiter, ABatchLargerThanTheWindowGoesThroughInsteadOfDeadlocking) {
  RateLimiter l({1.0, 10, 2.0});
  EXPECT_TRUE(l.try_insert(500));         // first transition allowed: the whole batch goes
  EXPECT_FALSE(l.try_insert(1));          // now far ahead: wait for the learner
  EXPECT_EQ(l.updates_available(), 492);  // 500 - (10 - 2)
  for (int i = 0; i < 492; ++i) ASSERT_TRUE(l.try_update());
  EXPECT_FALSE(l.try_update());
  EXPECT_TRUE(l.try_insert(1));
}

TEST(RateLimiter, BlockingCallsTimeOutWithoutRecording) {
  RateLimiter l({1.0, 10, 1.0});
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(l.update(30ms));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 30ms);
  EXPECT_EQ(l.counts().updates, 0);
  ASSERT_TRUE(l.insert(11, 0ms));
  EXPECT_FALSE(l.insert(1, 20ms));  // (12)*1 - 0 > 10 + 1
  EXPECT_EQ(l.counts().inserts, 11);
}

TEST(RateLimiter, AnUpdateWaitingForDataWakesOnInsert) {
  RateLimiter l({1.0, 3, 1.0});
  ASSERT_TRUE(l.try_insert(2));
  std::atomic<bool> done{false};
  std::thread learner([&] {
    EXPECT_TRUE(l.update(std::chrono::nanoseconds::max()));
    done = true;
  });
  std::this_thread::sleep_for(30ms);
  EXPECT_FALSE(done.load());
  ASSERT_TRUE(l.insert(1, 1s));
  learner.join();
  EXPECT_TRUE(done.load());
  EXPECT_EQ(l.counts().updates, 1);
}

TEST(RateLimiter, CloseWakesEveryWaiterForShutdown) {
  RateLimiter l({1.0, 1, 1.0});
  ASSERT_TRUE(l.try_insert(3));  // inserts now blocked
  std::thread ingest([&] { EXPECT_FALSE(l.insert(1, std::chrono::nanoseconds::max())); });
  RateLimiter starved({1.0, 100, 1.0});
  std::thread learner([&] { EXPECT_FALSE(starved.update(std::chrono::nanoseconds::max())); });
  std::this_thread::sleep_for(20ms);
  const auto t0 = std::chrono::steady_clock::now();
  l.close();
  starved.close();
  ingest.join();
  learner.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_TRUE(l.closed());
  EXPECT_FALSE(l.try_update());
  EXPECT_FALSE(l.try_insert());
  EXPECT_EQ(l.updates_available(), 0);
}

// The property the limiter exists for: the number of updates the learner gets
// to run depends on the transitions inserted, not on how many actors insert them.
std::int64_t run_with_actors(int actors, std::int64_t per_actor, std::int64_t batch) {
  RateLimiter l({0.5, 64, 16.0});
  std::atomic<int> running{actors};
  std::atomic<bool> invariant_ok{true};
  std::thread learner([&] {
    for (;;) {
      if (l.update(2ms)) {
        const auto c = l.counts();
        const double diff = static_cast<double>(c.inserts) * 0.5 - static_cast<double>(c.updates);
        if (diff < 64 * 0.5 - 16.0 - 1e-9) invariant_ok = false;  // never ahead beyond e
      } else if (running.load() == 0 && !l.can_update()) {
        return;
      }
    }
  });
  std::vector<std::thread> pushers;
  for (int a = 0; a < actors; ++a) {
    pushers.emplace_back([&] {
      for (std::int64_t i = 0; i < per_actor; i += batch) {
        while (!l.insert(batch, 10ms)) {
        }
      }
      --running;
    });
  }
  for (auto& p : pushers) p.join();
  learner.join();
  EXPECT_TRUE(invariant_ok.load());
  return l.counts().updates;
}

TEST(RateLimiter, UpdateCountIsIndependentOfTheNumberOfActors) {
  const std::int64_t one = run_with_actors(1, 4096, 16);
  const std::int64_t four = run_with_actors(4, 1024, 16);
  const std::int64_t eight = run_with_actors(8, 512, 16);
  EXPECT_EQ(one, four);
  EXPECT_EQ(one, eight);
  EXPECT_EQ(one, static_cast<std::int64_t>(std::floor(4096 * 0.5 - (64 * 0.5 - 16.0))));
}

TEST(RateLimiter, RestoreResumesFromCheckpointCounts) {
  RateLimiter l({1.0, 10, 2.0});
  l.restore({1000, 995});
  EXPECT_EQ(l.updates_available(), 0);  // diff 5 is below lo = 10 - 2 = 8
  EXPECT_FALSE(l.can_update());
  EXPECT_TRUE(l.try_insert(10));
  EXPECT_EQ(l.updates_available(), 7);
  EXPECT_THROW(l.restore({-1, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::learner
