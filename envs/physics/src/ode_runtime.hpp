// Process- and thread-wide set-up that ODE requires before any world is used.
#pragma once

namespace freefloat::envs::detail {

// Makes ODE usable on the calling thread: initialises the library once per
// process (dInitODE2, thread-safe through a function-local static) and
// allocates ODE's per-thread data once per thread (dAllocateODEDataForThread,
// through a thread_local). Both are released automatically at thread/process
// exit. Cheap after the first call on a thread; call it before touching ODE.
//
// This is not a singleton of ours: ODE itself keeps this state per process
// and per thread; the guard objects only make its init/close pairing RAII.
void ensure_ode_ready();

}  // namespace freefloat::envs::detail
