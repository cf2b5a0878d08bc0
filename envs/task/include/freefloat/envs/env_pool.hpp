// N environments of one scenario stepped together (in the manner of EnvPool).
//
//   EnvPool pool(load_scenario("random-all"), {.num_envs = 16, .threads = 2, .seed = 7});
//   pool.reset();
//   pool.step(actions);  // actions: num_envs x action_size, row i for env i
//   // transition of env i: (obs_before.row(i), actions.row(i), pool.rewards()[i],
//   //                       pool.final_observations().row(i), pool.terminated()[i])
//   // next action of env i from pool.observations().row(i)
//
// Env i is seeded with derive_seed(seed, i); its k-th episode (k = 0, 1, ...)
// with derive_seed(derive_seed(seed, i), k). An env whose episode ends
// (terminated or truncated) is reset within the same step() call: its
// final_observations() row is the last observation of the finished episode,
// its observations() row the first observation of the next; for envs that
// did not finish the two rows are equal. infos()[i] is the info of the step
// (with the finished episode's statistics), not of the reset.
// With threads > 1 the pool runs threads - 1 persistent workers plus the
// calling thread; they take envs one by one from a shared cursor (no fixed
// slices, so envs that need many adaptive substeps balance out). Results are
// bit-identical to threads = 1; an exception of an env step is rethrown from
// step() (the lowest env index first). step() allocates nothing.
#pragma once

#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

namespace freefloat::envs {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct EnvPoolOptions {
  int num_envs = 1;        // >= 1
  int threads = 1;         // >= 1; capped at num_envs
  std::uint64_t seed = 0;  // base seed
};

class EnvPool {
 public:
  EnvPool(const ScenarioConfig& scenario, const EnvPoolOptions& options);
  ~EnvPool();
  EnvPool(const EnvPool&) = delete;
  EnvPool& operator=(const EnvPool&) = delete;

  int size() const;
  int threads() const;
  int observation_size() const;
  int action_size() const;
  const ObservationLayout& observation_layout() const;

  // Starts episode 0 of every env (restarts the episode counters).
  void reset();
  // Steps every env with its row of `actions` (num_envs x action_size); throws
  // std::invalid_argument on a wrong shape or NaN (checked before any env moves).
  void step(const Eigen::Ref<const RowMatrixXf>& actions);

  const RowMatrixXf& observations() const;        // act on these next
  const RowMatrixXf& final_observations() const;  // reached by the last step
  const Eigen::VectorXf& rewards() const;
  const std::vector<std::uint8_t>& terminated() const;  // 0/1 per env
  const std::vector<std::uint8_t>& truncated() const;
  const std::vector<StepInfo>& infos() const;
  // Episodes finished so far by env i.
  std::int64_t episodes_done(int env) const;
  // Episodes ended by a physics divergence (StepInfo::diverged), all envs,
  // since construction; reset() does not clear it.
  std::int64_t diverged_episodes() const;
  const Env& env(int i) const;
  // The training curriculum's level of every env's next reset (Env::
  // set_curriculum_level); call between steps. Throws outside [0, 1].
  void set_curriculum_level(double level);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::envs
