// The end-to-end check of issue 6 with a trained snapshot (label slow): a
// policy trained briefly with `freefloat train --single-process` on `reach`
// (the default config, the joint-velocity penalty variant p_j = 0.005 of
// spec §4 to discourage wrist spin, 20 000 env steps: a short run, not a
// converged one — 175 s to 8 min on the shared 2-core VM, by its load), then the whole §7.6
// mission (target pose (1.0950, 0.1510, 0.6384, 0, 0, 0), a 400-step episode)
// on two simulated controllers.
//
// Two outcomes are possible and both are checked strictly:
//  - the bridge streams it: no alarm, and FK of the logged joint streams
//    reproduces the simulated EE and target paths through equivalence;
//  - the bridge refuses it at planning, because the policy turns the
//    simulated EE faster than a robot can follow (an IK branch jump between
//    two 25 ms steps): then nothing at all reached either controller.
// What a 20 000-step run gives today is the second (docs/stream-motion.md
// "Known limits"); the fast test checks the first with a PD stand-in.
#include "bridge_e2e_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;

TEST(BridgeE2eSlow, TrainedPolicyIsStreamedFaithfullyOrRefusedBeforeAnyMotion) {
  const TempDir dir("bridge-e2e-trained");
  const std::string run = dir.path + "/run";
  const CommandResult train = run_freefloat(
      "train --single-process --scenario reach --set reward.p_j=0.005 --max-env-steps 20000 "
      "--seed 3 --run-dir " +
      run);
  ASSERT_EQ(train.status, 0) << train.output;
  const std::string policy = run + "/snapshots/latest";
  ASSERT_TRUE(std::filesystem::exists(policy)) << train.output;

  E2eOptions e;
  e.policy = policy;
  e.out = dir.path + "/mission";
  e.max_steps = 400;
  const E2eResult r = run_e2e(e);
  if (r.status == 0) {
    std::cout << "trained policy: streamed\n";
    check_e2e(r, e);
    return;
  }
  std::cout << "trained policy: refused at planning\n" << r.output;
  EXPECT_THAT(r.output, HasSubstr("mission stopped at plan"));
  EXPECT_THAT(r.output, HasSubstr("IK solution jumps"));
  EXPECT_TRUE(r.alarms_a.empty());
  EXPECT_TRUE(r.alarms_b.empty());
  EXPECT_TRUE(logged_commands(e.out + "/robot_a_packets.csv").empty());
  EXPECT_TRUE(logged_commands(e.out + "/robot_b_packets.csv").empty());
}

}  // namespace
}  // namespace freefloat::bridge
