// The end-to-end check of issue 6 with a trained snapshot (label slow): a
// policy trained briefly with `freefloat train --single-process` on the
// `reach` scenario (TD3/DDPG per the default config, 20 000 env steps: a
// short run, not a converged one), then the full §7.6 mission
// (target pose (1.0950, 0.1510, 0.6384, 0, 0, 0), a whole 400-step episode)
// on two simulated controllers: no alarm, and FK of the logged joint streams
// reproduces the simulated EE and target paths through equivalence.
#include "bridge_e2e_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;

TEST(BridgeE2eSlow, TrainedPolicyMissionOnTwoRobotSims) {
  const TempDir dir("bridge-e2e-trained");
  const std::string run = dir.path + "/run";
  const CommandResult train = run_freefloat(
      "train --single-process --scenario reach --max-env-steps 20000 --seed 3 "
      "--run-dir " +
      run);
  ASSERT_EQ(train.status, 0) << train.output;
  const std::string policy = run + "/snapshots/latest";
  ASSERT_TRUE(std::filesystem::exists(policy)) << train.output;

  for (int cycle_ms : {8, 4}) {
    E2eOptions e;
    e.policy = policy;
    e.out = dir.path + "/mission-" + std::to_string(cycle_ms);
    e.max_steps = 400;
    e.cycle_ms = cycle_ms;
    const E2eResult r = run_e2e(e);
    ASSERT_EQ(r.status, 0) << r.output;
    check_e2e(r, e);
  }
}

}  // namespace
}  // namespace freefloat::bridge
