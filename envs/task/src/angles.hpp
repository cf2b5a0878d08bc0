// Angle helpers shared by the task's sources.
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

namespace freefloat::envs::detail {

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

// w >= 0, the observation's sign convention (docs/observation.md).
inline Eigen::Quaterniond sign_fixed(const Eigen::Quaterniond& q) {
  return q.w() < 0.0 ? Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

}  // namespace freefloat::envs::detail
