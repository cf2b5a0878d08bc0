#include "freefloat/common/progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace freefloat::common {

double remaining_seconds(std::int64_t env_steps, std::int64_t max_env_steps, double steps_per_s,
                         double elapsed_s, double max_minutes) {
  double eta = -1.0;
  if (max_env_steps > 0 && steps_per_s > 0) {
    eta = std::max(0.0, static_cast<double>(max_env_steps - env_steps) / steps_per_s);
  }
  if (max_minutes > 0) {
    const double by_time = std::max(0.0, 60.0 * max_minutes - elapsed_s);
    eta = eta < 0 ? by_time : std::min(eta, by_time);
  }
  return eta;
}

std::string format_duration(double seconds) {
  const auto s = static_cast<long long>(std::llround(std::max(0.0, seconds)));
  char buf[48];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%lld s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%lld min %02lld s", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lld h %02lld min", s / 3600, (s % 3600) / 60);
  }
  return buf;
}

}  // namespace freefloat::common
