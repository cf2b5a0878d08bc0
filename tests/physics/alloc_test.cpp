// Steady-state stepping and state readout allocate nothing: counted through
// replaced global operator new (our code, Eigen) and ODE's allocation hooks.
#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/rollout.hpp"

#include <gtest/gtest.h>
#include <ode/ode.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
void* ode_alloc(dsizeint size) {
  ++g_allocations;
  return std::malloc(size);
}
void* ode_realloc(void* p, dsizeint, dsizeint size) {
  ++g_allocations;
  return std::realloc(p, size);
}
void ode_free(void* p, dsizeint) { std::free(p); }
}  // namespace

// These replacements count allocations and pair malloc with free; GCC 12
// cannot see that pairing through gtest's inlined `new TestClass` and warns
// (-Wmismatched-new-delete, a known false positive for replaced operators).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace freefloat::envs {
namespace {

TEST(PhysicsAllocation, StepAndReadStateAllocateNothingInSteadyState) {
  dSetAllocHandler(ode_alloc);
  dSetReallocHandler(ode_realloc);
  dSetFreeHandler(ode_free);
  const ModelDescription m = load_model("ffsm6");
  const TorqueTable t = moderate_torques(m, 1, 60, 0.025);
  Physics sim(m);
  ArmState s;
  for (int k = 0; k < 10; ++k) {  // warm-up: ODE sizes its step arena on first use
    sim.step(t.u[k]);
    sim.read_state(s);
  }
  const long before = g_allocations.load();
  for (int k = 10; k < 60; ++k) {
    sim.step(t.u[k]);
    sim.read_state(s);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  InitialState home{JointVector::Zero(6), {}, {}};
  const long before_reset = g_allocations.load();
  sim.reset(home);
  EXPECT_EQ(g_allocations.load() - before_reset, 0);
  // Sanity: the counter does count.
  auto* probe = new int(3);
  EXPECT_GT(g_allocations.load(), before_reset);
  delete probe;
}

}  // namespace
}  // namespace freefloat::envs
