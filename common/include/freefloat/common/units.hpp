// Angle unit factors shared by every module: x_deg * kRadPerDeg is in
// radians, x_rad * kDegPerRad in degrees.
#pragma once

#include <numbers>

namespace freefloat::common {

inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

}  // namespace freefloat::common
