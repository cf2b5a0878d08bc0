// Progress lines of long runs (train, the local cluster): the ETA and how a
// duration reads.
#pragma once

#include <cstdint>
#include <string>

namespace freefloat::common {

// Seconds until the first budget to end: the step budget at the current step
// rate, and the wall-clock budget (minutes, of this process's run); < 0 when
// neither gives one (no budget, or a step budget with no rate yet).
double remaining_seconds(std::int64_t env_steps, std::int64_t max_env_steps, double steps_per_s,
                         double elapsed_s, double max_minutes);

// "42 s", "3 min 05 s", "2 h 07 min".
std::string format_duration(double seconds);

}  // namespace freefloat::common
