// The observation vector (spec §3, dissertation eq. 4.24), index by index.
//
// The layout depends only on the joint count and on whether the scenario has
// an obstacle; docs/observation.md lists it. In order:
//   q[n] (rad), dq[n] (rad/s), EE position (m), EE quaternion (w,x,y,z; w >= 0),
//   EE linear (m/s) and angular (rad/s) velocity, target position (m, noisy),
//   target quaternion (noisy, renormalised, w >= 0), target linear and angular
//   velocity (noisy), [obstacle position (m, noisy)], target - EE (m, from the
//   noisy target), d (m, noisy), ϑ (rad, noisy).
// Sizes: 6 joints: 43, 46 with obstacle; 3 joints: 37, 40 with obstacle.
//
// Optional learning features (ObservationOptions, scenario key `observation:`)
// are appended after ϑ, so the indices above never move:
//   sin q[n], cos q[n]   (joint_sincos: the unwrapped angles grow without bound
//                         when a joint spins; a network generalises over sin/cos)
//   ϑ-vector (3)         (orientation_error: the rotation vector of ξ_T ⊗ ξ_e*,
//                         inertial frame, |v| = ϑ; says which way to turn, which
//                         two raw quaternions leave the network to compute)
#pragma once

#include <string>
#include <vector>

namespace freefloat::envs {

struct ObservationEntry {
  std::string name;    // e.g. "q1", "ee_qw", "target_x", "d"
  std::string units;   // "rad", "rad/s", "m", "m/s", "1"
  bool noisy = false;  // multiplied by (1 + n) when the scenario has noise
};

struct ObservationLayout {
  std::vector<ObservationEntry> entries;
  int size() const { return static_cast<int>(entries.size()); }
  // Index of a named entry; throws std::out_of_range naming it if absent.
  int index(const std::string& name) const;
  std::vector<std::string> names() const;
};

// Appended learning features (see the top of this file); all off = the
// dissertation-style vector of docs/observation.md.
struct ObservationOptions {
  bool joint_sincos = false;
  bool orientation_error = false;
  bool operator==(const ObservationOptions&) const = default;
};

ObservationLayout make_observation_layout(int joint_count, bool has_obstacle,
                                          const ObservationOptions& options = {});

// The learning features a recorded layout (a snapshot's observation names)
// was built with, so a policy is run on the observation it was trained on.
ObservationOptions observation_options_of(const std::vector<std::string>& names);

}  // namespace freefloat::envs
