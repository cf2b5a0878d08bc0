// Inverse kinematics of the arm at reset (base at the origin, identity
// attitude, as ScenarioSampler places it): the joint angles that put the EE at
// a pose. Used only to draw training starts along the way to the target
// (ScenarioConfig::training_starts); the dynamics never use it.
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"

namespace freefloat::common {
class Rng;
}

namespace freefloat::envs::detail {

struct ReachIkResult {
  double position_error = 0.0;     // m
  double orientation_error = 0.0;  // rad
};

// Damped least squares on the 6-D pose error (orientation weighted by
// `orientation_weight` m/rad; 0 = position only), from home and from
// `random_seeds` further starts drawn from `rng` with every joint in
// [-pi/2, pi/2]; keeps the best. Angles come back wrapped to (-pi, pi].
// `scratch` is caller-owned so the solve does not allocate.
ReachIkResult solve_reach_ik(const ModelDescription& model, const Pose& target,
                             double orientation_weight, int random_seeds, common::Rng& rng,
                             JointVector& q, ArmState& scratch);

}  // namespace freefloat::envs::detail
