// A fixed team of threads that runs one function on every member at once
// (member 0 is the calling thread) with a barrier inside, for splitting one
// learner update over cores without per-update thread creation, locks or
// allocation. Waiting spins briefly then yields (a barrier lasts microseconds)
// and idle workers block on an atomic wait, so a team costs nothing between
// updates.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace freefloat::learner::detail {

class ThreadTeam {
 public:
  explicit ThreadTeam(int threads);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int size() const { return size_; }

  // Calls f(member) on every member and returns when all have returned.
  template <typename F>
  void run(F& f) {
    if (size_ == 1) {
      f(0);
      return;
    }
    ctx_ = &f;
    call_ = [](void* c, int m) { (*static_cast<F*>(c))(m); };
    launch_and_join();
  }

  // All members must call it the same number of times within run().
  void barrier();

 private:
  void launch_and_join();
  void worker(int member);
  static void spin_wait_pause(int& spins);

  int size_;
  void* ctx_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  std::atomic<std::uint64_t> epoch_{0};
  std::atomic<int> done_{0};
  std::atomic<int> arrived_{0};
  std::atomic<std::uint64_t> barrier_gen_{0};
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

}  // namespace freefloat::learner::detail
