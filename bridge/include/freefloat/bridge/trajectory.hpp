// Trajectory shaping: joint waypoints of the simulation (one per 25 ms
// control step) become controller-cycle samples (8 ms default, 4 ms option)
// with continuous position, velocity and acceleration, starting at rest from
// the robot's live joint position and ending at rest (testbed.md, "What a
// safe client does" 3; docs/bridge.md).
//
//   ShapingOptions opt;  opt.cycle_s = 0.008;
//   JointTrajectory t = shape_trajectory(live_q, waypoints, opt);
//   for (std::size_t k = 0; k < t.size(); ++k) send(t.position[k]);
//
// Shape (all segments quintic Hermite, so p, v, a are continuous everywhere):
//  - approach: from rest at `live` to the first waypoint, arriving with the
//    path's own velocity and acceleration there (one-sided differences); its
//    duration is the shortest (>= min_approach_s, >= approach_s) whose peak
//    velocity/acceleration/jerk stay within approach_fraction x approach_limits;
//  - path: one segment per waypoint interval, passing every waypoint, interior
//    rates from central differences of the waypoints;
//  - stop: if the path ends moving, a segment from the last waypoint's
//    velocity to rest (sized like the approach), which runs on past the last
//    waypoint by v·T/2 — the robot cannot stop on the spot. Near a range end
//    (approach_limits' lower/upper) the stop brakes harder, up to
//    stop_fraction_max of the limits, so that it comes to rest inside the
//    range; if even that cannot, shaping is refused (invalid_argument naming
//    the joint, the time, its position, speed and the limit).
// The robot is at rest at both ends. Samples are taken every cycle_s.
#pragma once

#include "freefloat/bridge/robot_model.hpp"

#include <cstddef>
#include <stdexcept>
#include <vector>

namespace freefloat::bridge {

struct ShapingOptions {
  double waypoint_dt_s = 0.025;    // simulation control step between waypoints (spec §3)
  double cycle_s = 0.008;          // controller cycle: 0.008 or 0.004
  double min_approach_s = 0.5;     // shortest approach from the live position
  double approach_fraction = 0.5;  // approach uses at most this fraction of approach_limits
  // A stop that would leave a joint's range may brake up to this fraction of
  // approach_limits (in [approach_fraction, 1]; below the safety layer's
  // 1 - margin, so that it does not slow the whole plan).
  double stop_fraction_max = 0.9;
  // The factor (>= 1) the caller will slow the shaped trajectory by
  // (time_scale) before streaming: the stop is planned for the rates as
  // streamed, so a path that must be slowed anyway brakes in less distance.
  double stop_time_scale = 1.0;
  double settle_s = 0.0;  // extra hold at the end (samples at the last waypoint)
  // Approach duration (s); 0 = the shortest allowed as described above. A
  // value shorter than that is raised to it. Two robots that must stay in
  // step (the mission) get the same value.
  double approach_s = 0.0;
  // Limits the approach and stop are planned for (normally the robot's, see
  // robot_model.hpp); velocity/acceleration/jerk entries must be > 0, and
  // lower < upper (the range the stop ends in).
  JointLimits approach_limits{};
};

// Samples at t_k = k·cycle_s, k = 0..size()-1; position[0] == live; the
// samples after the path's end (rounding to whole cycles, settle_s) hold it.
struct JointTrajectory {
  double cycle_s = 0.008;
  std::vector<JointVector> position;      // rad
  std::vector<JointVector> velocity;      // rad/s (analytic)
  std::vector<JointVector> acceleration;  // rad/s² (analytic)
  // Time (s from sample 0) at which each waypoint is passed, and the sample
  // nearest to it (cycles need not divide the waypoint step: 25 ms / 8 ms);
  // the approach ends at waypoint_time[0]; the stop segment (if any) starts
  // at waypoint_time.back() and ends at rest at position.back().
  std::vector<double> waypoint_time;
  std::vector<std::size_t> waypoint_sample;
  std::size_t size() const { return position.size(); }
  double duration_s() const {
    return position.empty() ? 0.0 : cycle_s * double(position.size() - 1);
  }
};

// A path whose stop cannot end inside a joint's range (what() names the
// joint, the time, its position, speed and the limit).
class ShapingRefused : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws std::invalid_argument for: no waypoints, a non-finite value (naming
// the waypoint and joint), cycle_s or waypoint_dt_s <= 0, cycle_s >
// waypoint_dt_s, limits or options out of range; ShapingRefused (message
// starts "trajectory: refused:") for a stop that cannot end inside the range.
JointTrajectory shape_trajectory(const JointVector& live, const std::vector<JointVector>& waypoints,
                                 const ShapingOptions& options);

// The shortest rest-to-rest approach from `live` to `first` under the rules
// above (a lower bound when the path starts moving; before rounding to cycles).
double approach_duration(const JointVector& live, const JointVector& first,
                         const ShapingOptions& options);

// Resamples a trajectory with time stretched by `factor` >= 1 (slower):
// the same path, velocity / factor, acceleration / factor². Piecewise quintic
// Hermite between the samples' (p, v, a). Used by the safety layer.
JointTrajectory time_scale(const JointTrajectory& trajectory, double factor);

}  // namespace freefloat::bridge
