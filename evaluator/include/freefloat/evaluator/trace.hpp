// A per-control-step recording of one evaluation episode, for the report's
// time plots (d, ϑ, torques, Σφ̇², base disturbance) and its 3-D replay
// (docs/reports.md).
//
//   SuiteOptions suite;  suite.seed = 1000;            // the run's suite
//   EpisodeTrace tr = trace_episode(policy, scenario, suite, 0);   // its episode 0
//   std::string json = to_json(tr);
//
// The episode is exactly episode `index` of evaluate(policy, scenario, suite)
// (same seed derive_seed(suite.seed, index), same deterministic policy), so
// tr.result equals that suite's results[index]. Recording allocates (it
// grows the vectors below); evaluate() itself records nothing and stays as
// fast as without traces.
#pragma once

#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/reward.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace freefloat::evaluator {

struct EpisodeTrace {
  std::string scenario;
  std::string model;
  int episode_index = 0;
  double control_dt = 0.0;  // s (spec §3)
  int joints = 0;
  int links = 0;
  EpisodeResult result;  // the episode's spec §6 figures, as evaluate() gives them

  // Task geometry, fixed during an episode (drawn at reset).
  envs::Pose target;
  bool has_obstacle = false;
  Eigen::Vector3d obstacle = Eigen::Vector3d::Zero();
  double obstacle_radius = 0.0;  // m
  envs::ConeConfig cone;         // eq. 4.49, in the target's frame
  bool cone_penalised = false;   // reward.p_cone != 0
  double d0 = 0.0;               // m, success threshold (spec §6)
  double theta0 = 0.0;           // rad
  bool success_needs_orientation = true;
  double base_size = 0.0;            // m, cube edge
  std::vector<double> link_radius;   // m, one per link (capsule radius)
  std::vector<double> torque_limit;  // N·m, one per joint

  // Samples k = 0 .. steps: k = 0 is the state after reset, k >= 1 the state
  // after control step k. Per-joint and per-link arrays are row-major
  // (sample k, joint j at [k * joints + j]).
  std::vector<double> time;               // s
  std::vector<double> d;                  // m, eq. 4.38 (true state)
  std::vector<double> theta;              // rad, eq. 4.40-4.41
  std::vector<double> reward;             // R of the step ending at k (0 at k = 0)
  std::vector<double> torque;             // N·m applied during the step ending at k (0 at k = 0)
  std::vector<double> joint_angle;        // rad
  std::vector<double> joint_rate_sq;      // Σ_i φ̇_i² at sample k, rad²/s²
  std::vector<double> joint_rate_sq_cum;  // Σ over samples 1..k (evaluate()'s joint_rate_sq)
  std::vector<envs::Pose> base;           // base CoM pose
  std::vector<envs::Pose> ee;             // end-effector pose
  std::vector<Eigen::Vector3d> link_proximal;  // [k * links + i]
  std::vector<Eigen::Vector3d> link_distal;    // [k * links + i]
  std::vector<unsigned char> obstacle_flag;    // a link too close to the obstacle at k
  std::vector<unsigned char> self_collision_flag;

  int samples() const { return static_cast<int>(time.size()); }
};

// Runs and records suite episode `index` (0 <= index < suite.episodes).
// Throws std::invalid_argument when the index is out of range or the policy
// does not fit the scenario (naming both sizes).
EpisodeTrace trace_episode(const policy::Policy& policy, const envs::ScenarioConfig& scenario,
                           const SuiteOptions& suite, int index);

// One JSON object: the scalars above, "result" (as evaluate()'s per-episode
// entries), quaternions as [w, x, y, z], per-joint series as one array per
// joint ("torque": [[j1 ...], [j2 ...]]), link points as one flat
// [x, y, z, ...] array per sample. Angles in degrees where the key ends in _deg.
std::string to_json(const EpisodeTrace& trace);

}  // namespace freefloat::evaluator
