// Gravity compensation of the wrist force/torque sensor (thesis §7.3,
// eq. 7.1-7.6; spec §8) and identification of the payload's weight and
// centre of gravity from readings in several poses (Ceres least squares).
//
//   Payload p = identify_payload(readings);             // >= 3 distinct orientations
//   ContactWrench c = contact_wrench(reading, p);        // F_c and r × F_c
//
// Frames: R is the rotation from the inertial (lab) frame to the sensor
// frame (eq. 7.1), so R·W is the payload weight seen by the sensor;
// W = mass · gravity (gravity = (0, 0, -9.80665) m/s² unless given).
//   F_0 = R·W,  M_0 = r_0 × (R·W)                    (7.1, 7.2)
//   F_c = F - R·W - bias_F                           (7.5)
//   r × F_c = M - r_0 × (R·W) - bias_M               (7.6)
// r_0 is the payload CoG in the sensor frame. The sensor bias (offset at
// zero load) is identified with the payload and removed; it is zero when
// readings were tared.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace freefloat::bridge {

struct Wrench {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // N, sensor frame
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // N·m, sensor frame, about its origin
};

struct Payload {
  double mass = 0.0;                                      // kg
  Eigen::Vector3d cog = Eigen::Vector3d::Zero();          // m, sensor frame (r_0)
  Eigen::Vector3d bias_force = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d bias_moment = Eigen::Vector3d::Zero();  // N·m
  Eigen::Vector3d gravity{0.0, 0.0, -9.80665};            // m/s², inertial frame
};

// One static reading: the sensor's orientation and what it measured.
struct GravityReading {
  Eigen::Matrix3d R_sensor_from_inertial = Eigen::Matrix3d::Identity();
  Wrench wrench;
};

// The contact force F_c and the contact moment r × F_c (eq. 7.5, 7.6).
struct ContactWrench {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
};

// The payload's wrench as the sensor sees it at orientation R (7.1, 7.2, plus bias).
Wrench gravity_wrench(const Payload& payload, const Eigen::Matrix3d& R_sensor_from_inertial);
ContactWrench contact_wrench(const GravityReading& reading, const Payload& payload);

struct IdentifyOptions {
  bool estimate_bias = true;  // false: readings are tared (bias fixed at zero)
  Eigen::Vector3d gravity{0.0, 0.0, -9.80665};
};

struct PayloadFit {
  Payload payload;
  double rms_force_residual = 0.0;   // N
  double rms_moment_residual = 0.0;  // N·m
  int readings = 0;
};

// Least-squares fit of mass, CoG (and bias) to the readings. Throws
// std::invalid_argument if there are fewer than 3 readings (2 without bias),
// a non-finite value (naming the reading), or the orientations do not
// excite every parameter (e.g. all gravity directions in the sensor frame
// nearly parallel: the message asks for poses at least 30° apart).
PayloadFit identify_payload(const std::vector<GravityReading>& readings,
                            const IdentifyOptions& options = {});

}  // namespace freefloat::bridge
