// Scores a policy on a fixed, seeded evaluation suite (spec §6).
//
//   SuiteOptions suite;  suite.episodes = 100;  suite.seed = 7;
//   EvalSummary s = evaluate(policy, envs::load_scenario("reach"), suite);
//
// Episode i of a suite starts from envs seed derive_seed(suite.seed, i), so a
// suite is the same set of initial conditions for every snapshot, in every
// process. The policy acts deterministically (no exploration noise).
// Definitions (spec §6):
//   success         d < d0 and ϑ < ϑ0 at the end of the episode (the scenario's
//                   d0/ϑ0; position only for the 3-DOF cases);
//   capture_avoid   success and no obstacle contact during the episode;
//   min_d, min_theta  the smallest pose errors reached during the episode;
//   joint_rate_sq   Σ over the episode's control steps of Σ_i φ̇_i² (rad²/s²),
//                   the quantity the velocity penalty p_j weighs (Fig. 5.23);
//   time_to_capture the first time (s) from which the success condition held
//                   to the end of the episode; only for successful episodes.
//   target_position where the episode's target started (drawn at reset), for
//                   "success by region" (docs/reports.md).
//   diverged        the physics ran away (envs::StepInfo::diverged) and the env
//                   cut the episode short, truncated: its figures are those
//                   of the step it stopped at. Counted in diverged_episodes
//                   (and still in the rates' denominators: a policy that
//                   drives the physics beyond what it integrates has failed).
// A full per-step recording of one suite episode (for plots and the 3-D
// replay) is in freefloat/evaluator/trace.hpp; evaluate() records none.
#pragma once

#include "freefloat/envs/scenario.hpp"
#include "freefloat/policy/policy.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace freefloat::evaluator {

struct SuiteOptions {
  int episodes = 100;      // episodes in the suite
  std::uint64_t seed = 0;  // the suite's seed: episode i uses derive_seed(seed, i)
};

struct EpisodeResult {
  std::uint64_t seed = 0;
  int steps = 0;
  double episode_return = 0.0;
  bool success = false;
  bool capture_avoid = false;
  bool obstacle_contact = false;
  bool self_collision = false;
  bool diverged = false;     // the physics ran away: the episode was cut short
  double final_d = 0.0;      // m
  double final_theta = 0.0;  // rad
  double min_d = 0.0;        // m
  double min_theta = 0.0;    // rad
  double joint_rate_sq = 0.0;
  double time_to_capture = -1.0;  // s; -1 when the episode did not succeed
  Eigen::Vector3d target_position = Eigen::Vector3d::Zero();  // m, at reset (inertial frame)
  bool has_obstacle = false;
  Eigen::Vector3d obstacle_position = Eigen::Vector3d::Zero();  // m, when has_obstacle
};

struct EvalSummary {
  std::string scenario;
  int episodes = 0;
  double success_rate = 0.0;        // 0-1
  double capture_avoid_rate = 0.0;  // 0-1
  double min_d_mean = 0.0;          // m
  double min_theta_deg_mean = 0.0;  // degrees
  double final_d_mean = 0.0;        // m
  double return_mean = 0.0;
  double joint_rate_sq_mean = 0.0;
  double time_to_capture_mean = -1.0;  // s, over successful episodes; -1 if none
  int diverged_episodes = 0;           // episodes cut short by a physics divergence
  std::vector<EpisodeResult> results;
};

// Called after each episode with (episodes done, suite size).
using Progress = std::function<void(int, int)>;

// Throws std::invalid_argument when the policy does not fit the scenario
// (observation or action size), naming both sizes.
EvalSummary evaluate(const policy::Policy& policy, const envs::ScenarioConfig& scenario,
                     const SuiteOptions& suite, const Progress& progress = {});

// One JSON object (keys as the fields above, diverged_episodes included;
// `per_episode` lists results when with_episodes, each with "diverged",
// "target": [x, y, z] and, with an obstacle, "obstacle": [x, y, z]), e.g. for
// `freefloat evaluate --json`.
std::string to_json(const EvalSummary& summary, bool with_episodes = false);
// A short human-readable table (its last line: the diverged episodes).
std::string to_text(const EvalSummary& summary);

}  // namespace freefloat::evaluator
