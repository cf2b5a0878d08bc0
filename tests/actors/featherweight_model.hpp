// Test helper: a scenario whose physics provably diverges (the model of
// tests/task/divergence_test.cpp). Its last joint, a wrist roll with an
// axial inertia of 1e-6 kg·m², gains ~75 000 rad/s per control step at its
// 3 N·m limit, beyond what the adaptive substeps integrate: any policy that
// drives that joint near its limit ends the episode within a few steps,
// truncated with info.diverged, while zero torques never diverge. Shared by
// tests/actors, tests/evaluator and tests/services.
#pragma once

#include "freefloat/envs/scenario.hpp"

#include <filesystem>
#include <fstream>
#include <string>

namespace freefloat::testing_support {

inline constexpr const char* kFeatherweightWristModel = R"(name: featherweight-wrist
base: {mass: 1700, size: 0.75, inertia: [1434, 1434, 1434]}
links:
  - {mass: 5,  length: 0.25, inertia: [0.0292, 0.0292, 0.0063], axis: [0, 0, 1], torque_limit: 6}
  - {mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], axis: [0, 1, 0], torque_limit: 6}
  - {mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     axis: [0, 1, 0], torque_limit: 6}
  - {mass: 10, length: 0.20, inertia: [0.215, 0.215, 0.0125],   axis: [0, 0, 1], torque_limit: 3}
  - {mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     axis: [0, 1, 0], torque_limit: 3}
  - {name: feather, mass: 5, length: 0.20, inertia: [0.0292, 0.0292, 0.000001], axis: [0, 0, 1], torque_limit: 3}
)";

// Writes the model to DIR/featherweight-wrist.yaml and returns its absolute path.
inline std::string write_featherweight_model(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const std::filesystem::path p = std::filesystem::absolute(dir / "featherweight-wrist.yaml");
  std::ofstream(p) << kFeatherweightWristModel;
  return p.string();
}

// `reach` on that model with the fast physics preset.
inline envs::ScenarioConfig featherweight_reach(const std::filesystem::path& dir) {
  envs::ScenarioConfig s = envs::load_scenario("reach");
  s.model = write_featherweight_model(dir);
  s.physics = "fast";
  return s;
}

}  // namespace freefloat::testing_support
