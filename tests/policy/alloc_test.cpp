// Forward passes must not allocate (team rule: no heap allocation per step).
// Two counters: a replacement operator new (C++ allocations), and, outside
// sanitizer builds, malloc/calloc/realloc/memalign wrappers, because Eigen
// allocates with malloc, not operator new. Under ASan the malloc wrappers
// would fight ASan's own, so only operator new is counted there.
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/random_policy.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define FREEFLOAT_ALLOC_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FREEFLOAT_ALLOC_TEST_SANITIZED 1
#endif
#endif

namespace {
std::atomic<long> g_new_calls{0};
std::atomic<long> g_malloc_calls{0};
}  // namespace

// The replacements pair malloc with free by design; GCC cannot see that
// every operator new here is malloc-backed.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  const std::size_t align = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(align, (n + align - 1) / align * align)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#if !defined(FREEFLOAT_ALLOC_TEST_SANITIZED) && defined(__GLIBC__)
// glibc's own entry points; memory from them is freed by glibc's free.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  *out = __libc_memalign(a, n);
  return *out ? 0 : ENOMEM;
}
}
#define FREEFLOAT_ALLOC_TEST_COUNTS_MALLOC 1
#endif

namespace freefloat::policy {
namespace {

struct Counts {
  long news;
  long mallocs;
};
Counts counts() { return {g_new_calls.load(), g_malloc_calls.load()}; }

TEST(PolicyAllocation, ForwardCallsDoNotAllocate) {
  RandomPolicyOptions o;
  o.hidden = {400, 300};
  // With rate feedback: its path runs after the network on every call.
  PolicySnapshot snapshot = make_random_snapshot(o);
  snapshot.rate_feedback.observation_index = {6, 7, 8, 9, 10, 11};
  snapshot.rate_feedback.gain = Eigen::VectorXf::Constant(6, 0.5f);
  const Policy policy(snapshot);
  auto ws = policy.make_workspace(256);
  Eigen::VectorXf obs = Eigen::VectorXf::LinSpaced(32, -1.0f, 1.0f);
  Eigen::VectorXd obs_d = obs.cast<double>();
  Eigen::VectorXf out(6);
  Eigen::MatrixXf batch = Eigen::MatrixXf::Random(32, 300);  // > capacity: two chunks
  Eigen::MatrixXf batch_out(6, 300);
  // An env pool's layout: one observation per row, row-major.
  using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMatrixXf rows = batch.transpose();
  RowMatrixXf rows_out(300, 6);
  // Sanity: the counters see allocations at all.
  const Counts before_probe = counts();
  { auto probe = policy.make_workspace(4); }
  const Counts after_probe = counts();
  EXPECT_GT(after_probe.news, before_probe.news);
#ifdef FREEFLOAT_ALLOC_TEST_COUNTS_MALLOC
  EXPECT_GT(after_probe.mallocs, before_probe.mallocs);
#endif

  policy.act(obs, out, ws);  // warm-up (first-use statics inside Eigen)
  policy.act_batch(batch, batch_out, ws);
  const Counts before = counts();
  for (int k = 0; k < 20; ++k) {
    policy.act(obs, out, ws);
    policy.torques(obs, out, ws);
    policy.act(obs_d, out, ws);
    policy.torques(obs_d, out, ws);
    policy.act_batch(batch, batch_out, ws);
    policy.torques_batch(batch, batch_out, ws);
    policy.torques_batch(batch.leftCols(7), batch_out.leftCols(7), ws);
    policy.act_batch(rows.transpose(), rows_out.transpose(), ws);  // binds without a copy
  }
  const Counts after = counts();
  EXPECT_EQ(after.news - before.news, 0) << "operator new calls during forward passes";
  EXPECT_EQ(after.mallocs - before.mallocs, 0) << "malloc calls during forward passes";
#ifndef FREEFLOAT_ALLOC_TEST_COUNTS_MALLOC
  std::cout << "note: malloc is not counted in sanitizer builds (only operator new)\n";
#endif
}

}  // namespace
}  // namespace freefloat::policy
