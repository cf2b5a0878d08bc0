// Helpers shared by the environment tests.
#pragma once

#include "freefloat/envs/scenario.hpp"

#include <numbers>
#include <string>

namespace freefloat::envs::test_support {

inline constexpr double kDeg = std::numbers::pi / 180.0;

// A built-in scenario with an override map laid over it.
inline ScenarioConfig with(const std::string& name, const std::string& overrides) {
  ScenarioConfig s = load_scenario(name);
  apply_scenario_overrides(s, overrides, "test");
  return s;
}

}  // namespace freefloat::envs::test_support
