// Open-loop rollout (spec §7): play a torque sequence, record the motion.
//
// The CSV formats are those of spec §7, read and written here so that the
// `freefloat rollout` command is a thin wrapper and the formats are testable:
//   IN.csv   header `t,u1,...,un`; one row per control step; torques in N·m,
//            held constant over the step; t strictly increasing, rows spaced
//            by the control step.
//   OUT.csv  header `t,base_x,...,lx,ly,lz` (rollout_csv_header); one row at
//            t = t0 and one after each control step, all values `%.17g`.
// Bad input is refused with the source, line and column, never clipped.
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::envs {

// A torque sequence: times (start of each control step) and torques.
struct TorqueTable {
  std::vector<double> t;
  std::vector<JointVector> u;
};

// Thrown for a malformed torque file; what() names source, line and column.
class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses IN.csv text for `model`. Refuses (CsvError): an empty file, a wrong
// header, a wrong column count, a non-numeric or non-finite cell, a torque
// beyond the model's limit (|u_j| > limit_j), t not strictly increasing, and
// row spacing other than `control_dt` (relative tolerance 1e-3).
TorqueTable parse_torque_csv(std::string_view text, const std::string& source,
                             const ModelDescription& model, double control_dt);
TorqueTable read_torque_csv(const std::string& path, const ModelDescription& model,
                            double control_dt);
// Writes a table in IN.csv format (`%.17g`).
std::string torque_csv(const TorqueTable& table);

// OUT.csv header for n joints, and one row of the state (no newline added).
std::string rollout_csv_header(int joints);
void append_rollout_row(const ArmState& state, double t, std::string& out);

// Runs the table from the physics' current state; returns the OUT.csv text
// (header + t0 row + one row per step). Torques are checked by the parser,
// not here. Throws std::runtime_error naming the row if the physics diverges
// (Physics::diverged), rather than writing a truncated or garbage file.
std::string rollout_csv(Physics& physics, const TorqueTable& table);

// Smooth "moderate" open-loop torques for tests and the accuracy study: per
// joint, a seeded sum of two sines (0.1-0.3 Hz and 0.3-0.8 Hz) whose
// amplitude is min(0.8 * limit, 10 s^-2 * I_j), I_j the inertia about joint j
// of everything distal to it at home; then, if a simulation at the default
// preset peaks above 1.05 * peak_rate on any joint, all amplitudes are
// scaled down until it does not (the issue's "peak joint rates up to about
// 10 rad/s"; docs/physics.md gives the measured peaks per model).
TorqueTable moderate_torques(const ModelDescription& model, std::uint64_t seed, int steps,
                             double control_dt, double peak_rate = 10.0);

}  // namespace freefloat::envs
