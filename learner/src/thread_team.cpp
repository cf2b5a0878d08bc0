#include "thread_team.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace freefloat::learner::detail {

ThreadTeam::ThreadTeam(int threads) : size_(threads < 1 ? 1 : threads) {
  for (int m = 1; m < size_; ++m) threads_.emplace_back([this, m] { worker(m); });
}

ThreadTeam::~ThreadTeam() {
  stop_.store(true, std::memory_order_release);
  epoch_.fetch_add(1, std::memory_order_acq_rel);
  epoch_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void ThreadTeam::spin_wait_pause(int& spins) {
  // ~ a few microseconds of pause-spinning, then yield so a descheduled
  // partner (the VM's two cores are shared with builds) can run.
  if (++spins < 4000) {
#if defined(__x86_64__)
    _mm_pause();
#endif
  } else {
    std::this_thread::yield();
  }
}

void ThreadTeam::launch_and_join() {
  done_.store(0, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_acq_rel);
  epoch_.notify_all();
  call_(ctx_, 0);
  int spins = 0;
  while (done_.load(std::memory_order_acquire) != size_ - 1) spin_wait_pause(spins);
}

void ThreadTeam::worker(int member) {
  std::uint64_t seen = 0;
  for (;;) {
    int spins = 0;
    std::uint64_t e;
    while ((e = epoch_.load(std::memory_order_acquire)) == seen) {
      if (++spins > 20000) {
        epoch_.wait(seen, std::memory_order_acquire);  // idle: block in the kernel
        spins = 0;
      }
#if defined(__x86_64__)
      _mm_pause();
#endif
    }
    seen = e;
    if (stop_.load(std::memory_order_acquire)) return;
    call_(ctx_, member);
    done_.fetch_add(1, std::memory_order_acq_rel);
  }
}

void ThreadTeam::barrier() {
  if (size_ == 1) return;
  const std::uint64_t gen = barrier_gen_.load(std::memory_order_acquire);
  if (arrived_.fetch_add(1, std::memory_order_acq_rel) == size_ - 1) {
    arrived_.store(0, std::memory_order_relaxed);
    barrier_gen_.fetch_add(1, std::memory_order_acq_rel);
    return;
  }
  int spins = 0;
  while (barrier_gen_.load(std::memory_order_acquire) == gen) spin_wait_pause(spins);
}

}  // namespace freefloat::learner::detail
