// The tumbling target's motion from robot B's wrist force/torque readings
// (thesis §7.3, Fig. 7.5): each reading, gravity-compensated with the
// identified payload (gravity.hpp, eq. 7.5-7.6), is the push acting on the
// mock-up; the push moves the target as a free rigid body (no gravity in
// orbit), and it acts after the gravity compensation delay t_gc.
//
//   std::vector<TimedReading> r = read_timed_ft_readings_csv("push.csv");
//   TargetBody body{.mass = 12.0, .inertia = I, .position = p0};
//   std::vector<MotionSample> m = target_motion(r, payload, body, {.compensation_delay_s = 0.1});
//
// Frames: the target's body axes are the sensor's (the mock-up is bolted to
// it); the body's origin is its centre of gravity, at payload.cog in the
// sensor frame. A reading's contact force F_c (sensor frame) pushes the CoG
// with R_lab_from_sensor F_c; its moment about the CoG is
// (r x F_c) - cog x F_c (body frame). Between readings the push is held;
// before the first reading acts (t_0 + t_gc) there is none.
// Integration: translation exact for a push held over a step; rotation by
// Euler's equations, I w' = M - w x I w, with the orientation advanced by
// exp(w h) per step h.
#pragma once

#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/gravity.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <string_view>
#include <vector>

namespace freefloat::bridge {

struct TargetBody {
  double mass = 0.0;                                      // kg, > 0
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity();  // kg·m², about the CoG, body axes
  Eigen::Vector3d position = Eigen::Vector3d::Zero();     // m, lab frame, the CoG at t_0
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // lab_from_body at t_0
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();               // m/s, lab frame
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       // rad/s, body frame
};

struct DisturbanceOptions {
  double compensation_delay_s = 0.0;  // t_gc, >= 0
  double step_s = 0.001;              // integration step, (0, 0.1]
  double output_every_s = 0.004;      // one MotionSample per interval (Stream Motion's 4 ms)
  // Contact force / moment magnitudes below these are sensor noise left
  // after compensation, not a push (0: none).
  double force_deadband_n = 0.0;
  double moment_deadband_nm = 0.0;
};

struct MotionSample {
  double t = 0.0;                                                   // s, the readings' clock
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               // m, lab
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // lab_from_body
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();               // m/s, lab
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       // rad/s, body
  Eigen::Vector3d force = Eigen::Vector3d::Zero();                  // N, lab: the push acting at t
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();                 // N·m, body, about the CoG
};

// The push of one reading: contact force in the lab frame and contact
// moment about the CoG in the body frame, after the deadbands.
struct Push {
  Eigen::Vector3d force_lab = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment_body = Eigen::Vector3d::Zero();
};
Push push_of(const GravityReading& reading, const Payload& payload,
             const DisturbanceOptions& options = {});

// The motion from the first reading's time to the last's + t_gc, sampled
// every options.output_every_s (first sample: the initial state at t_0).
// Throws std::invalid_argument for no readings, times that are not finite
// or do not increase, a mass <= 0, an inertia that is not symmetric
// positive definite, a non-finite initial state or options out of range.
std::vector<MotionSample> target_motion(const std::vector<TimedReading>& readings,
                                        const Payload& payload, const TargetBody& body,
                                        const DisturbanceOptions& options = {});

// MOTION.csv: t_s, x_m, y_m, z_m, w_deg, p_deg, r_deg (FANUC W, P, R of
// lab_from_body, as the readings' columns), vx_m_s, vy_m_s, vz_m_s,
// wx_rad_s, wy_rad_s, wz_rad_s (body), fx_n, fy_n, fz_n (lab push).
std::string motion_csv(const std::vector<MotionSample>& motion);

// FANUC W, P, R in degrees of a lab_from_body rotation (Rz(r) Ry(p) Rx(w)).
Eigen::Vector3d wpr_deg(const Eigen::Quaterniond& lab_from_body);

// MOTION.csv back into samples (t, position, orientation; the velocity,
// rate and force columns when present). The columns t_s, x_m, y_m, z_m,
// w_deg, p_deg, r_deg are required, in any order; the others of
// motion_csv are optional; any other column, a non-finite value, times
// that do not increase or no samples: std::invalid_argument naming the
// file, line and column.
std::vector<MotionSample> parse_motion_csv(std::string_view text, std::string_view source);
std::vector<MotionSample> read_motion_csv(const std::string& path);

// A push the robot simulator scripts (the e2e check of the sensor loop):
// `force_lab` through the centre of gravity and `moment_body` about it,
// acting from start_s to end_s.
struct ScriptedPush {
  double start_s = 0.0;
  double end_s = 0.0;
  Eigen::Vector3d force_lab = Eigen::Vector3d::Zero();    // N, lab frame
  Eigen::Vector3d moment_body = Eigen::Vector3d::Zero();  // N·m, body axes
};

// The true motion under scripted pushes from t = 0 to duration_s, one
// sample per integration step (each sample's force/moment: the push over
// the step that ended there). Throws std::invalid_argument for a bad body,
// step, duration or push.
std::vector<MotionSample> scripted_motion(const TargetBody& body,
                                          const std::vector<ScriptedPush>& pushes,
                                          double duration_s, double step_s = 0.001);

// What robot B's sensor reads along `motion` with `payload` on it, at
// rate_hz: the sensor turning with the target (its axes are the body's),
// the payload's weight and bias (gravity_wrench) plus the push.
std::vector<TimedReading> readings_of(const std::vector<MotionSample>& motion,
                                      const Payload& payload, double rate_hz);

// READINGS.csv in the format read_timed_ft_readings_csv reads (t_s, w_deg,
// p_deg, r_deg, fx_n .. tz_nm).
std::string readings_csv(const std::vector<TimedReading>& readings);

// The pose of `motion` at time t (linear in position, slerp in
// orientation between samples; the first sample before it starts, the
// last after it ends). `motion` must not be empty.
Eigen::Isometry3d motion_pose_at(const std::vector<MotionSample>& motion, double t);

}  // namespace freefloat::bridge
