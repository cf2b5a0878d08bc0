// The end-to-end check with a TRAINED snapshot (label slow): the
// test trains its own policy with `freefloat train --single-process` on
// `reach` (seed 3, 60 000 env steps: a fixed budget, not wall time; the
// joint-velocity penalty variant p_j = 0.005 of spec §4, which calms the
// simulated wrist), then runs the §7.6 mission (target pose (1.0950, 0.1510,
// 0.6384, 0, 0, 0)) with it on two simulated controllers. 14-18 min on the
// shared 2-core VM, nearly all of it training.
//
// 1. The whole 400-step episode. A briefly trained policy moves the
//    simulated EE where no M-20iD/25 can follow (docs/bridge.md "Measured":
//    a loop through the spacecraft body, a spinning wrist). Either the
//    bridge streams it faithfully (no alarm, FK of the logged commands
//    reproduces the simulated paths), or it refuses it at planning with the
//    reason (a joint wound past its range, a path faster than the joints, a
//    pose out of reach) and nothing at all reached either controller.
// 2. The longest prefix of the same episode that plans (searched by dry
//    runs) is streamed for real: no alarm, path reproduced. At least the
//    first second of the trained policy's motion must be streamable. (195
//    and 190 are in the search since the stop after the last waypoint
//    brakes inside the joint ranges: 190 was once refused, J2 at 160.3 deg.)
#include "bridge_e2e_util.hpp"
#include "freefloat/common/atomic_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::AnyOf;
using ::testing::HasSubstr;

std::string mission_json(const std::string& dir) {
  std::ifstream in(dir + "/mission.json");
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(BridgeE2eSlow, TrainedPolicyIsStreamedWhereARobotCanFollowItAndRefusedElsewhere) {
  const TempDir dir("bridge-e2e-trained");
  const std::string run = dir.path + "/run";
  const CommandResult train = run_freefloat(
      "train --single-process --scenario reach --set reward.p_j=0.005 --max-env-steps 60000 "
      "--seed 3 --no-report --run-dir " +
      run);
  ASSERT_EQ(train.status, 0) << train.output;
  const std::string policy = run + "/snapshots/latest";
  ASSERT_TRUE(std::filesystem::exists(policy)) << train.output;

  // 1. The whole episode.
  E2eOptions e;
  e.policy = policy;
  e.out = dir.path + "/mission";
  e.max_steps = 400;
  const E2eResult r = run_e2e(e);
  std::cout << "full episode: " << mission_json(e.out) << "\n";
  if (r.status == 0) {
    std::cout << "trained policy, 400 steps: streamed\n";
    check_e2e(r, e);
  } else {
    std::cout << "trained policy, 400 steps: refused at planning\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr("mission stopped at plan"));
    EXPECT_THAT(
        r.output,
        AnyOf(HasSubstr("cannot follow the simulated path"), HasSubstr("leaves the robot's reach"),
              HasSubstr("IK failed at simulation step"), HasSubstr("safety: refused trajectory")));
    EXPECT_TRUE(r.alarms_a.empty());
    EXPECT_TRUE(r.alarms_b.empty());
    EXPECT_EQ(r.sessions_a, 0U);
    EXPECT_EQ(r.sessions_b, 0U);
    EXPECT_TRUE(logged_commands(e.out + "/robot_a_packets.csv").empty());
    EXPECT_TRUE(logged_commands(e.out + "/robot_b_packets.csv").empty());
  }

  // 2. The longest prefix that plans, streamed for real.
  int steps = 0;
  for (int n : {400, 300, 250, 200, 195, 190, 150, 100, 80, 60, 40}) {
    const CommandResult dry =
        run_freefloat("bridge --dry-run --policy " + policy + " --target-pose " + e.target_pose +
                      " --scenario reach --max-steps " + std::to_string(n) + " --testbed " +
                      testbed_path() + " --out " + dir.path + "/dry-" + std::to_string(n));
    if (dry.status == 0) {
      steps = n;
      break;
    }
  }
  ASSERT_GE(steps, 40) << "not even the first second of the trained policy's motion plans";
  E2eOptions p = e;
  p.out = dir.path + "/prefix";
  p.max_steps = steps;
  const E2eResult rp = run_e2e(p);
  std::cout << "prefix of " << steps << " steps: " << mission_json(p.out) << "\n";
  for (const auto& al : rp.alarms_a)
    std::cout << "robot A alarm " << al.code << " " << al.message << "\n";
  for (const auto& al : rp.alarms_b)
    std::cout << "robot B alarm " << al.code << " " << al.message << "\n";
  ASSERT_EQ(rp.status, 0) << rp.output;
  EXPECT_THAT(rp.output, HasSubstr("mission complete"));
  check_e2e(rp, p);
}

// 3. A policy that learned to approach its targets (tests/data/README.md):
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
