// The reward of spec §4 (dissertation §4.3), term by term.
//
//   R = -k_d·d - k_ϑ·ϑ[deg] + r_d·[d<d0] + r_ϑ·[d<d0 ∧ ϑ<ϑ0] - p_l·[self-collision]
//       - p_base·[link-base contact] - p_Ob·[obstacle too close] - p_cone·[EE outside cone]
//       - p_j·Σφ̇² - k_Δd·(d_t - d_{t-1})
//
// Every term is switched on by a non-zero coefficient and off by zero (so a
// YAML override `reward.p_j: 0.005` turns the velocity penalty on). The
// collision flags are evaluated whatever the coefficients: they feed the
// step info, termination and the reset redraw (spec §5 / §6.1).
//
// Usage: fill a TaskGeometry from ArmState + target + obstacle, then
// `evaluate_reward(config, geometry, arm, previous_d, terms)`; terms.total is R.
// Allocation-free.
#pragma once

#include "freefloat/envs/physics.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace freefloat::envs {

// How "too close" is measured between two links, or a link and the obstacle.
enum class CollisionMeasure {
  kCom,      // distance between centres of mass (dissertation eq. 4.46 / 4.48)
  kCapsule,  // surface clearance: segment-to-segment distance minus both radii
};

// The safety cone of eq. 4.49 on the target's approach axis. Cone frame: the
// apex at the target point, the axis running from the apex outward along
// `axis` (expressed in the target's frame; default -z_T, the side an EE
// aligned with the target comes from), the base disc `height` away with
// `radius`. In eq. 4.49's frame (base at z = 0, apex at z = h) a point is
// inside iff 0 <= z <= h and x² + y² <= (z - h)²·r²/h² (the dissertation's
// "z >= 0, z <= 0" is a typo for 0 <= z <= h).
struct ConeConfig {
  double height = 0.3;                                     // h, m (> 0)
  double radius = 0.15;                                    // r at the base, m (> 0)
  Eigen::Vector3d axis = Eigen::Vector3d(0.0, 0.0, -1.0);  // unit, target frame
  // The penalty applies only when d < activation_distance ("when the EE is in
  // close proximity", §4.3.3.3). Default (< 0): activation at d < height.
  double activation_distance = -1.0;
};

struct RewardConfig {
  // Guidance (eq. 4.42); k_theta is per degree of ϑ (spec §4 table).
  double k_d = 0.0;
  double k_theta = 0.0;
  // §5.2.3 change-of-distance guidance -k_dd·(γ_s·d_t - d_{t-1}), and the same
  // for ϑ (k_dtheta, per degree); the first step is guided from the reset.
  // Both are potential-based shaping F = γ_s·Φ(s') - Φ(s) with
  // Φ = -(k_dd·d + k_dtheta·ϑ_deg): with γ_s the learner's γ they leave the
  // optimal policy of the rest of the reward unchanged (Ng et al. 1999);
  // γ_s = 1 is the dissertation's §5.2.3 term.
  double k_dd = 0.0;
  double k_dtheta = 0.0;
  double shaping_gamma = 1.0;  // γ_s, [0, 1]
  // Sparse terms (eq. 4.43-4.44). d0 and theta0 are also the success thresholds (spec §6).
  double d0 = 0.15;                    // m
  double theta0 = 0.2617993877991494;  // rad (15°); YAML gives theta0_deg
  double r_d = 0.0;
  double r_theta = 0.0;
  // Self-collision (eq. 4.46): non-adjacent links (|i - j| >= 2) closer than d_l.
  double p_l = 0.0;
  double d_l = 0.3;  // m: centre distance (kCom) or surface clearance (kCapsule)
  CollisionMeasure self_measure = CollisionMeasure::kCom;
  // Link-to-base contact (spec §4, the dissertation's §8.2 limitation): any link
  // but the first (mounted on the base) whose capsule clearance to the base cube
  // is below base_margin.
  double p_base = 0.0;
  double base_margin = 0.0;  // m
  // Obstacle (eq. 4.48): a link within d_ob of the obstacle.
  double p_ob = 0.0;
  double d_ob = 0.3;  // m: centre distance (kCom) or surface clearance (kCapsule)
  CollisionMeasure obstacle_measure = CollisionMeasure::kCom;
  // Cone (eq. 4.49).
  double p_cone = 0.0;
  ConeConfig cone;
  // Joint-velocity penalty (eq. 4.51): -p_j·Σφ̇².
  double p_j = 0.0;
  // Success (spec §6): d < d0, and ϑ < ϑ0 when true (false for the 3-DOF cases,
  // which have no orientation goal).
  bool success_needs_orientation = true;
};

// Where the target and obstacle are; the arm comes from ArmState.
struct TaskGeometry {
  Pose target;
  bool has_obstacle = false;
  Eigen::Vector3d obstacle = Eigen::Vector3d::Zero();
  double obstacle_radius = 0.1;  // m (Table 5.6)
  double base_size = 0.75;       // m, cube edge
};

// Each term's signed contribution to R, the error measures and the flags.
struct RewardTerms {
  double position = 0.0;            // -k_d·d
  double orientation = 0.0;         // -k_ϑ·ϑ_deg
  double distance_change = 0.0;     // -k_dd·(γ_s·d - d_prev)
  double orientation_change = 0.0;  // -k_dtheta·(γ_s·ϑ_deg - ϑ_prev_deg)
  double position_bonus = 0.0;      // +r_d
  double orientation_bonus = 0.0;   // +r_ϑ
  double self_collision = 0.0;      // -p_l
  double base_contact = 0.0;        // -p_base
  double obstacle = 0.0;            // -p_ob
  double cone = 0.0;                // -p_cone
  double joint_velocity = 0.0;      // -p_j·Σφ̇²
  double total = 0.0;

  double d = 0.0;                      // m, eq. 4.38
  double theta = 0.0;                  // rad, eq. 4.40-4.41
  double min_self_distance = 0.0;      // in the self measure's units (m)
  double min_obstacle_distance = 0.0;  // in the obstacle measure's units (m); +inf without obstacle
  bool self_collision_flag = false;
  bool base_contact_flag = false;
  bool obstacle_flag = false;
  bool outside_cone_flag = false;  // outside the cone *and* within activation distance
  bool success = false;            // spec §6 at this instant
};

// The terms that depend on the goal (the target pose): d, ϑ, the guidance
// and change-of-distance terms, both bonuses, the cone, and `success`. Sets
// only those fields of `out`; goal_reward() is their sum. evaluate_reward()
// uses the same code, so R = goal_reward + the goal-independent terms exactly;
// hindsight relabelling (hindsight.hpp) swaps the first part for a new goal.
// previous_d / previous_theta (rad): the last step's d and ϑ, < 0 for none
// (the change terms are then 0).
void evaluate_goal_terms(const RewardConfig& config, const Pose& target, const Pose& ee,
                         double previous_d, double previous_theta, RewardTerms& out);
// The same with no previous ϑ (the change-of-orientation term is 0).
void evaluate_goal_terms(const RewardConfig& config, const Pose& target, const Pose& ee,
                         double previous_d, RewardTerms& out);
double goal_reward(const RewardTerms& terms);

// ϑ = 2·acos(|Re(ξ_T ⊗ ξ_e*)|), in [0, π]; q and -q give the same value.
double orientation_error(const Eigen::Quaterniond& target, const Eigen::Quaterniond& ee);
// The rotation vector (axis x angle, inertial frame) of ξ_T ⊗ ξ_e*, the short
// way round; its norm is orientation_error(target, ee) for unit inputs. The
// observation's ϑ-vector feature, hindsight relabelling and the reset IK use it.
Eigen::Vector3d orientation_error_vector(const Eigen::Quaterniond& target,
                                         const Eigen::Quaterniond& ee);

// Eq. 4.49 for a point, in the cone convention above.
bool inside_cone(const ConeConfig& cone, const Pose& target, const Eigen::Vector3d& point);

// Minimum distance between two segments [p0,p1] and [q0,q1].
double segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

// Minimum distance from segment [p0,p1] to an axis-aligned-in-its-frame cube
// (centre, orientation, edge length); 0 when they intersect.
double segment_box_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Pose& box,
                            double edge);

// Self-collision measure over non-adjacent link pairs (|i-j| >= 2). `radii`
// holds each link's capsule radius (used by kCapsule). +inf with < 3 links.
double min_self_distance(CollisionMeasure measure, const ArmState& arm, const double* radii);
// Obstacle measure over all links (+inf with no links).
double min_obstacle_distance(CollisionMeasure measure, const ArmState& arm, const double* radii,
                             const Eigen::Vector3d& centre, double obstacle_radius);
// Smallest capsule clearance between a link (except the first) and the base cube.
double min_base_clearance(const ArmState& arm, const double* radii, double base_size);

// Evaluates every term. `previous_d` / `previous_theta` < 0 mean "no
// previous step" (the change terms are then 0). `radii` has arm.link_count entries.
void evaluate_reward(const RewardConfig& config, const TaskGeometry& geometry, const ArmState& arm,
                     const double* radii, double previous_d, double previous_theta,
                     RewardTerms& out);
void evaluate_reward(const RewardConfig& config, const TaskGeometry& geometry, const ArmState& arm,
                     const double* radii, double previous_d, RewardTerms& out);

}  // namespace freefloat::envs
