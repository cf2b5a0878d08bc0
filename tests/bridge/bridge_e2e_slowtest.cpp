// The end-to-end checks with TRAINED snapshots (label slow), each the
// whole 400-step §7.6 mission (target pose (1.0950, 0.1510, 0.6384, 0, 0, 0))
// on two simulated controllers: the plan, the stream, no alarm, and the
// logged commands reproducing the simulated EE and target paths.
#include "bridge_e2e_util.hpp"
#include "freefloat/common/atomic_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;

std::string mission_json(const std::string& dir) {
  std::ifstream in(dir + "/mission.json");
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// 1. The policy zoo's §5.3.1 reach snapshot (policies/README.md, trained on
//    the pitching-wrist ffsm6): it flies the mission's target, which it was
//    not trained on, and streams it whole (about 38 s of stream, the plan
//    slowed 3.3x to fit the limits; measured 2026-12-20).
TEST(BridgeE2eSlow, TheZoosReachSnapshotStreamsTheWhole400StepMission) {
  const TempDir dir("bridge-e2e-zoo");
  E2eOptions e;
  e.policy = source_path("policies/s5.3.1-reach/policy.pb");
  e.out = dir.path + "/mission";
  e.max_steps = 400;
  const E2eResult r = run_e2e(e);
  std::cout << "zoo s5.3.1-reach snapshot, 400 steps: " << mission_json(e.out) << "\n";
  for (const auto& al : r.alarms_a)
    std::cout << "robot A alarm " << al.code << " " << al.message << "\n";
  for (const auto& al : r.alarms_b)
    std::cout << "robot B alarm " << al.code << " " << al.message << "\n";
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("mission complete"));
  check_e2e(r, e);
}

// 2. A policy that learned to approach its targets (tests/data/README.md):
//    its whole 400-step §7.6 mission plans, both controllers follow it
//    without an alarm, and the logged commands reproduce the simulated EE
//    and target paths. ~2 min, most of it the 71 s stream (8 859 samples,
//    the plan slowed 6.1x to fit the limits). The snapshot was trained on
//    the roll-wrist chain, so the mission simulates that arm.
TEST(BridgeE2eSlow, AnApproachingPolicyStreamsTheWhole400StepMission) {
  const TempDir dir("bridge-e2e-approaching");
  std::string scenario = common::read_file(source_path("envs/scenarios/random-target.yaml"));
  const std::string model_line = "\nmodel: ffsm6\n";
  ASSERT_NE(scenario.find(model_line), std::string::npos);
  scenario.replace(scenario.find(model_line), model_line.size(), "\nmodel: ffsm6-roll-wrist\n");
  const std::string scenario_file = dir.path + "/random-target.yaml";
  common::write_file_atomically(scenario_file, scenario);
  E2eOptions e;
  e.policy = source_path("tests/data/ffsm6-random-target-run-n-v16198.pb");
  e.scenario = scenario_file;
  e.out = dir.path + "/mission";
  e.max_steps = 400;
  const E2eResult r = run_e2e(e);
  std::cout << "approaching policy, 400 steps: " << mission_json(e.out) << "\n";
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("mission complete"));
  check_e2e(r, e);
}

}  // namespace
}  // namespace freefloat::bridge
