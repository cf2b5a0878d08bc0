// Ties the learner's update rate to the rate at which transitions arrive, in
// the manner of Reverb's SampleToInsertRatio rate limiter, so that a run's
// results do not depend on how many actors feed it.
//
//   RateLimiter limiter({.updates_per_insert = 0.25, .min_size_to_update = 10000,
//                        .error_buffer = 256});
//   // ingest thread, per accepted batch of n transitions:
//   if (!limiter.insert(n, 100ms)) { /* timed out or closed: check stop flag, retry */ }
//   // learner thread, per update:
//   if (limiter.update(100ms)) run_one_update();
//   // shutdown: limiter.close();  (wakes every waiter; later calls return false)
//
// Exact semantics. With I inserts and U updates recorded so far, r =
// updates_per_insert, m = min_size_to_update and e = error_buffer, let
//   diff = I*r - U,   lo = m*r - e,   hi = m*r + e.
// - An update may proceed iff I >= m and diff - 1 >= lo (after it, the
//   learner is at most e updates ahead of the ratio).
// - An insert of n transitions may proceed iff (I+1)*r - U <= hi (its first
//   transition keeps the learner at most e updates behind the ratio); all n
//   are then recorded. A batch can overshoot hi by at most (n-1)*r, which is
//   what lets a batch larger than the window through instead of deadlocking.
// - Before I reaches m every insert is allowed and no update is.
// So after the warm-up, |U - (I - m)*r| <= e + (batch-1)*r at all times: the
// learner does r updates per transition on average whatever the actor count.
//
// Deadlocks and how they are avoided.
// - Insert and update both blocked at once is impossible: the constructor
//   requires e >= max(1, r), and then diff < lo + 1 and diff > hi - r cannot
//   both hold.
// - Actors stop (end of run, all died, learner unreachable): updates wait for
//   data forever. Every blocking call therefore takes a timeout, and close()
//   wakes all waiters for shutdown; a closed limiter refuses everything.
// - The learner stops updating (shutdown, crash of the update thread): the
//   ingest thread waits in insert(); same remedy (timeout, close()).
// - One thread doing both inserts and updates must not block on itself: use
//   try_insert()/try_update() there, never insert()/update() with a long wait.
// Thread-safe; waiters are woken on every state change.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace freefloat::learner {

struct RateLimiterOptions {
  // Learner updates per inserted transition (r); > 0.
  double updates_per_insert = 1.0;
  // Transitions inserted before the first update (m); >= 1.
  std::int64_t min_size_to_update = 1000;
  // Tolerance in updates (e); >= max(1, updates_per_insert).
  double error_buffer = 100.0;
};

class RateLimiter {
 public:
  struct Counts {
    std::int64_t inserts = 0;
    std::int64_t updates = 0;
  };

  // Throws std::invalid_argument naming the field, its value and the allowed range.
  explicit RateLimiter(const RateLimiterOptions& options);

  const RateLimiterOptions& options() const { return options_; }

  // Non-blocking: record and return true if allowed now, else false.
  bool try_insert(std::int64_t n = 1);
  bool try_update();
  // Blocking: wait up to `timeout` until allowed, then record. False on
  // timeout or once closed (nothing recorded). A timeout of
  // std::chrono::nanoseconds::max() waits without limit (until allowed or closed).
  bool insert(std::int64_t n, std::chrono::nanoseconds timeout);
  bool update(std::chrono::nanoseconds timeout);

  bool can_insert() const;
  bool can_update() const;
  // How many updates would be allowed now without further inserts.
  std::int64_t updates_available() const;

  // Wakes every waiter; from now on all calls return false.
  void close();
  bool closed() const;

  Counts counts() const;  // both, read together
  // For resume from a checkpoint: sets the counts as they were saved.
  void restore(const Counts& counts);

 private:
  bool insert_allowed_locked() const;
  bool update_allowed_locked() const;
  template <class Pred>
  bool wait(std::unique_lock<std::mutex>& lock, std::chrono::nanoseconds timeout, Pred allowed);

  RateLimiterOptions options_;
  double lo_;
  double hi_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  Counts counts_;
  bool closed_ = false;
};

}  // namespace freefloat::learner
