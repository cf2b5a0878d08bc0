// Learning check of the learning core: on the 3-DOF fixed-base
// reach (spec §5 `reach3-fixed-base`, dissertation §5.2.1) with the target
// drawn per episode, a fixed env-step budget of training must give a policy
// that ends within d < 0.1 m of the target in at least half of 100 seeded
// evaluation episodes (an untrained policy: 0 %). Budget and settings:
// configs/reach3-fixed-base-random-target.yaml (TD3, 200 000 env steps).
// The run is deterministic on one machine but not across CPUs (likely the
// BLAS kernels OpenBLAS picks per CPU); measured finals of this budget, seeds 1 / 2 / 3: 67 / 67 /
// 100 % on the 2-core AMD EPYC VM of docs/experiments/2026-12-21-reach-check-seeds.md,
// 96 % for seed 1 on an earlier machine. The bound leaves room for that
// spread; the 90 % figure is a benchmark (docs/learning.md).
// Not a timing: only the env-step budget is fixed.
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

namespace freefloat::training {
namespace {

TEST(ReachLearning, FixedBaseRandomTargetReachesHalfTheTargets) {
  const TrainConfig config = load_train_config(std::string(FREEFLOAT_SOURCE_DIR) +
                                               "/configs/reach3-fixed-base-random-target.yaml");
  const std::string dir = ::testing::TempDir() + "/freefloat-reach-learning";
  std::filesystem::remove_all(dir);
  TrainerOptions hooks;
  hooks.progress = &std::cerr;
  const RunSummary run = train_single_process(config, dir, hooks);
  ASSERT_EQ(run.env_steps, config.max_env_steps);

  // 100 episodes of a suite the run never evaluated on, on the run's own
  // (randomised-target) scenario.
  const policy::Policy policy(policy::load_snapshot(dir + "/snapshots/latest"));
  evaluator::SuiteOptions suite;
  suite.episodes = 100;
  suite.seed = 424242;
  const evaluator::EvalSummary eval = evaluator::evaluate(policy, config.scenario, suite);
  std::cerr << evaluator::to_text(eval);
  EXPECT_DOUBLE_EQ(config.scenario.reward.d0, 0.1);  // success = d < 0.1 m at the end
  EXPECT_GE(eval.success_rate, 0.50);
}

}  // namespace
}  // namespace freefloat::training
