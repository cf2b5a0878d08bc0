// Kinematic reachability of a scenario: the ceiling of every success rate.
//
// For each of N episodes, drawn exactly as the evaluation suite draws them
// (episode i: Env::reset(derive_seed(seed, i)) on evaluation_scenario), a
// multi-start local search over the arm's joint angles finds the best pose
// the arm can take for the episode's target: the smallest orientation error ϑ
// with position error d < d0 (the smallest d where success judges d only),
// among configurations without self-collision, link-base contact or obstacle
// contact under the task's own measures (reward.d_l, base_margin, d_ob).
// An episode is reachable when that pose meets the reward's success rule.
//
// Assumption: the base is held fixed at the origin with identity attitude.
// The free-floating base moves while the arm does (and by how much depends
// on the path), so this is kinematic reachability from the reset pose.
//
//   ReachabilityOptions o;  o.samples = 100;  o.seed = 1;
//   ReachabilityReport r = reachability(load_scenario("random-target"), o);
//   r.reachable_fraction;   // of the episodes any policy could succeed on at all
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/scenario.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace freefloat::envs {

struct ReachabilityOptions {
  int samples = 100;       // episodes, >= 1
  std::uint64_t seed = 0;  // suite seed: episode i uses envs seed derive_seed(seed, i)
  int random_starts = 32;  // local searches per episode besides the one from home, >= 0
  // Called after each episode with (episodes done, samples).
  std::function<void(int, int)> progress;
};

struct EpisodeReachability {
  int index = 0;
  std::uint64_t env_seed = 0;  // derive_seed(seed, index): what Env::reset is given
  Pose target;
  bool has_obstacle = false;
  Eigen::Vector3d obstacle = Eigen::Vector3d::Zero();
  JointVector q;                // the best configuration found, rad, each in (-pi, pi]
  double d = 0.0;               // m, at q
  double theta = 0.0;           // rad, at q
  bool collision_free = false;  // false only when no start found a collision-free pose
  bool reachable = false;       // collision-free and the success rule holds at q
};

struct ReachabilityReport {
  std::string scenario;
  std::string model;
  std::uint64_t seed = 0;
  int samples = 0;
  int random_starts = 0;
  double d0 = 0.0;      // m
  double theta0 = 0.0;  // rad
  bool success_needs_orientation = true;
  double reachable_fraction = 0.0;  // 0-1
  // Over the episodes' best poses: ϑ (rad) and d (m).
  double median_best_theta = 0.0;
  double worst_best_theta = 0.0;
  double median_best_d = 0.0;
  double worst_best_d = 0.0;
  std::vector<EpisodeReachability> episodes;
};

// Throws std::invalid_argument for samples < 1 or random_starts < 0, and the
// scenario's own errors (validate_scenario: e.g. a joints list that does not
// match the model's joint count; load_model: an unknown model).
ReachabilityReport reachability(const ScenarioConfig& scenario, const ReachabilityOptions& options);

}  // namespace freefloat::envs
