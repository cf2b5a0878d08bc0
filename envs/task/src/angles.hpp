// Angle helpers shared by the task's sources.
#pragma once

#include <cmath>
#include <numbers>

namespace freefloat::envs::detail {

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

}  // namespace freefloat::envs::detail
