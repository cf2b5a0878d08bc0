// Reachability on the 200-episode suites of docs/scenarios.md ("Reachability"):
// a regression check of the solver (a weaker search finds fewer reachable
// episodes) and of the two 6-DOF chains.
#include "freefloat/envs/reachability.hpp"
#include "freefloat/envs/scenario.hpp"

#include <gtest/gtest.h>

#include <string>

namespace freefloat::envs {
namespace {

constexpr double kDeg = 0.017453292519943295;

ReachabilityReport run(const std::string& scenario, const std::string& model) {
  ScenarioConfig s = load_scenario(scenario);
  apply_scenario_overrides(s, "model: " + model, "test");
  ReachabilityOptions o;
  o.samples = 200;
  o.seed = 1;
  return reachability(s, o);
}

// Measured (docs/scenarios.md): ffsm6 0.975, ffsm6-roll-wrist 0.785.
TEST(ReachabilitySuites, RandomTargetOnBothChains) {
  const ReachabilityReport pitch = run("random-target", "ffsm6");
  EXPECT_GE(pitch.reachable_fraction, 0.96);
  EXPECT_LT(pitch.median_best_theta, 2.0 * kDeg);
  const ReachabilityReport roll = run("random-target", "ffsm6-roll-wrist");
  EXPECT_GE(roll.reachable_fraction, 0.70);
  EXPECT_LE(roll.reachable_fraction, 0.85);
}

// Measured: ffsm6 0.745, ffsm6-roll-wrist 0.935 (the drawn attitudes favour the roll wrist).
TEST(ReachabilitySuites, RandomTargetOrientationOnBothChains) {
  const ReachabilityReport pitch = run("random-target-orientation", "ffsm6");
  EXPECT_GE(pitch.reachable_fraction, 0.70);
  EXPECT_LE(pitch.reachable_fraction, 0.80);
  const ReachabilityReport roll = run("random-target-orientation", "ffsm6-roll-wrist");
  EXPECT_GE(roll.reachable_fraction, 0.90);
}

// Measured: 1.0 on both chains, every pose collision-free with the obstacle.
TEST(ReachabilitySuites, RandomAllIsReachableOnBothChains) {
  for (const std::string model : {"ffsm6", "ffsm6-roll-wrist"}) {
    const ReachabilityReport r = run("random-all", model);
    EXPECT_DOUBLE_EQ(r.reachable_fraction, 1.0) << model;
    for (const auto& e : r.episodes) EXPECT_TRUE(e.collision_free) << model << " " << e.index;
  }
}

}  // namespace
}  // namespace freefloat::envs
