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
// Shape: an approach segment from `live` to the first waypoint (a minimum-jerk
// quintic, zero velocity and acceleration at both ends, its duration the
// shortest that keeps its peak velocity/acceleration/jerk under
// `approach_limits` scaled by approach_fraction, at least min_approach_s),
// then one quintic Hermite segment per waypoint interval. Interior waypoint
// rates are central differences of the waypoints; the first and last
// waypoints have zero velocity and acceleration; so p, v, a are continuous
// everywhere and the robot is at rest at both ends. Samples are taken every
// cycle_s; the last sample is the last waypoint exactly.
#pragma once

#include "freefloat/bridge/robot_model.hpp"

#include <cstddef>
#include <vector>

namespace freefloat::bridge {

struct ShapingOptions {
  double waypoint_dt_s = 0.025;    // simulation control step between waypoints (spec §3)
  double cycle_s = 0.008;          // controller cycle: 0.008 or 0.004
  double min_approach_s = 0.5;     // shortest approach from the live position
  double approach_fraction = 0.5;  // approach uses at most this fraction of approach_limits
  double settle_s = 0.0;           // extra hold at the end (samples at the last waypoint)
  // Limits the approach duration is planned for (normally the robot's, see
  // robot_model.hpp); velocity/acceleration/jerk entries must be > 0.
  JointLimits approach_limits{};
};

// Samples at t_k = k·cycle_s, k = 0..size()-1; position[0] == live.
struct JointTrajectory {
  double cycle_s = 0.008;
  std::vector<JointVector> position;      // rad
  std::vector<JointVector> velocity;      // rad/s (analytic)
  std::vector<JointVector> acceleration;  // rad/s² (analytic)
  // Index of the sample at which each waypoint is reached (waypoint i at
  // waypoint_sample[i]); the approach occupies samples [0, waypoint_sample[0]].
  std::vector<std::size_t> waypoint_sample;
  std::size_t size() const { return position.size(); }
  double duration_s() const {
    return position.empty() ? 0.0 : cycle_s * double(position.size() - 1);
  }
};

// Throws std::invalid_argument for: no waypoints, a non-finite value (naming
// the waypoint and joint), cycle_s or waypoint_dt_s <= 0, or cycle_s > waypoint_dt_s.
JointTrajectory shape_trajectory(const JointVector& live, const std::vector<JointVector>& waypoints,
                                 const ShapingOptions& options);

// Resamples a trajectory with time stretched by `factor` >= 1 (slower):
// the same path, velocity / factor, acceleration / factor². Piecewise quintic
// Hermite between the samples' (p, v, a). Used by the safety layer.
JointTrajectory time_scale(const JointTrajectory& trajectory, double factor);

}  // namespace freefloat::bridge
