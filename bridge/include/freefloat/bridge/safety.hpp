// The safety layer, last before the wire (testbed.md "What a safe client
// does" 2; docs/bridge.md "Limits and margins"). Two entry points:
//
//   // 1. Every trajectory, before streaming starts (pure function):
//   SafetyLimits lim = safety_limits(model.limits, 0.05);      // 5 % margin
//   SafeTrajectory s = enforce_limits(traj, live_q, lim);     // SafetyError if it cannot be made
//   safe
//   // s.trajectory is traj, slowed by s.time_scale >= 1 if that was needed
//
//   // 2. Every command, just before it is sent:
//   CommandGuard guard(lim, cycle_s, live_q);                 // robot at rest at live_q
//   guard.check(q_next);   // SafetyError, state unchanged, if q_next would break a limit
//
// What is checked is what the controller sees: the commanded positions and
// their backward finite differences at the cycle time,
//   v_k = (q_k - q_{k-1}) / dt,  a_k = (v_k - v_{k-1}) / dt,  j_k = (a_k - a_{k-1}) / dt,
// starting from the robot at rest at `live` (q_{-1} = q_{-2} = ... = live),
// and ending at rest (the stream stops after the last sample, so the
// differences into a repeated last sample are checked as well).
// Each must stay within (1 - margin) × the limit, margin >= 5 %. A position
// outside the limits, a non-finite value, or a first sample away from
// `live` is refused; rate violations are cured by time scaling up to
// max_time_scale, beyond which the trajectory is refused. Nothing unsafe is
// ever returned.
#pragma once

#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/trajectory.hpp"

#include <stdexcept>
#include <string>

namespace freefloat::bridge {

// Thrown when a trajectory or command cannot be made safe; what() names the
// sample, the joint, the quantity, the value and the limit.
class SafetyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Effective limits: the robot's limits with the margin applied (rates scaled
// by 1 - margin, the position range shrunk by margin_position_rad at each end).
struct SafetyLimits {
  JointLimits limits;                // already reduced by the margin
  double margin = 0.05;              // the rate margin that was applied (>= 0.05)
  double margin_position_rad = 0.0;  // the position margin that was applied
};

// Throws std::invalid_argument if margin < 0.05 or >= 1, margin_position_rad < 0,
// or any limit is not finite and positive (lower < upper for positions).
SafetyLimits safety_limits(const JointLimits& robot_limits, double margin = 0.05,
                           double margin_position_rad = 0.0);

struct SafetyOptions {
  bool allow_time_scaling = true;     // false: refuse any rate violation
  double max_time_scale = 10.0;       // refuse if slowing more than this would be needed
  double start_tolerance_rad = 1e-6;  // |position[0] - live| allowed (per joint)
};

struct SafeTrajectory {
  JointTrajectory trajectory;  // safe to stream sample by sample
  double time_scale = 1.0;     // 1 = unchanged
  // Peak |v|, |a|, |j| (finite differences) over the limit, worst joint; each <= 1.
  double peak_velocity_ratio = 0.0;
  double peak_acceleration_ratio = 0.0;
  double peak_jerk_ratio = 0.0;
};

// The finite-difference ratios of `trajectory` against `limits` (for reports
// and tests), without changing anything. Fields as in SafeTrajectory.
SafeTrajectory measure(const JointTrajectory& trajectory, const JointVector& live,
                       const SafetyLimits& limits);

// Returns a trajectory that passes every check, or throws SafetyError.
SafeTrajectory enforce_limits(const JointTrajectory& trajectory, const JointVector& live,
                              const SafetyLimits& limits, const SafetyOptions& options = {});

// Per-command check with the finite-difference history of the commands sent.
class CommandGuard {
 public:
  // The robot is at rest at `live` (rad). cycle_s > 0.
  CommandGuard(SafetyLimits limits, double cycle_s, const JointVector& live);
  // Throws SafetyError (and keeps its state) if `next` breaks any limit;
  // otherwise records it as sent.
  void check(const JointVector& next);
  // True if `next` would pass check(), without recording it.
  bool would_pass(const JointVector& next, std::string* why = nullptr) const;
  const JointVector& last() const { return q1_; }

 private:
  SafetyLimits limits_;
  double dt_;
  JointVector q1_, v1_, a1_;  // last command and its finite-difference rates
};

}  // namespace freefloat::bridge
