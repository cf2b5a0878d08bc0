#include "ode_runtime.hpp"

#include <ode/ode.h>

#include <stdexcept>

namespace freefloat::envs::detail {
namespace {

struct OdeLibrary {
  OdeLibrary() {
    // Manual thread clean-up: each thread's data is released by its own
    // OdeThreadData, never by another thread's allocation call.
    if (dInitODE2(dInitFlagManualThreadCleanup) == 0) {
      throw std::runtime_error("ODE initialisation (dInitODE2) failed");
    }
  }
  ~OdeLibrary() { dCloseODE(); }
  OdeLibrary(const OdeLibrary&) = delete;
  OdeLibrary& operator=(const OdeLibrary&) = delete;
};

struct OdeThreadData {
  OdeThreadData() {
    if (dAllocateODEDataForThread(dAllocateMaskAll) == 0) {
      throw std::runtime_error("ODE per-thread data allocation (dAllocateODEDataForThread) failed");
    }
  }
  ~OdeThreadData() { dCleanupODEAllDataForThread(); }
  OdeThreadData(const OdeThreadData&) = delete;
  OdeThreadData& operator=(const OdeThreadData&) = delete;
};

}  // namespace

void ensure_ode_ready() {
  static OdeLibrary library;
  thread_local OdeThreadData thread_data;
  (void)library;
  (void)thread_data;
}

}  // namespace freefloat::envs::detail
