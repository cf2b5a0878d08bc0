// The free-floating multibody simulation on ODE.
//
// Physics owns an ODE world built from a ModelDescription: a free (or
// welded) base, one body per link, hinge joints driven by torques, zero
// gravity, no contacts (collisions are evaluated by the task, not simulated).
// One control step of length dt is integrated in `substeps` ODE steps with
// the torques held constant. The state is read out in ArmState.
#pragma once

#include "freefloat/envs/model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>
#include <string>

namespace freefloat::envs {

// How the gyroscopic term w x (I w) of each body enters the integration.
enum class Gyroscopic {
  kImplicit,      // ODE's explicit term off; an implicit (backward-Euler, one Newton step) torque
                  // is added per substep instead. Stable for the thin links; see docs/physics.md.
  kExtrapolated,  // explicit term added per substep with w extrapolated to the substep start
                  // (second order together with `leapfrog`)
  kOde,           // ODE's own term (dBodySetGyroscopicMode on, explicit, first order)
  kOff,           // no gyroscopic term at all (wrong physics; only for the study)
};

struct PhysicsOptions {
  double control_dt = 0.025;  // s, spec §3 (Table 5.2/5.4)
  int substeps = 8;           // ODE steps per control step; default chosen in docs/physics.md
  Gyroscopic gyroscopic = Gyroscopic::kExtrapolated;
  double erp = 1.0;    // ODE error reduction parameter (hinge drift correction), [0, 1]
  double cfm = 1e-10;  // ODE constraint force mixing (softness), >= 0
  // ODE's step (velocity kick, then drift with the new velocity) is leapfrog
  // with the velocities half a substep early. With `leapfrog` on, the first
  // substep of each control step uses the mean of the old and new torques
  // (the exact kick across the torque jump) and the readout extrapolates the
  // velocities to the end of the step: second order instead of first.
  bool leapfrog = true;
  bool finite_rotation = true;  // dBodySetFiniteRotationMode: exact exp-map attitude update
  // Adaptive substeps. A light link under full torque spins up to hundreds of
  // rad/s (ffsm6's wrist pitch: ~40 rad/s per second at 3 N·m, a roll wrist
  // ~480), and ODE's maximal-coordinate step loses accuracy once a body
  // turns by a large angle per substep (most of all a pitching link, whose
  // CoM whirls round its hinge). A control step is therefore split into
  // ceil(max|w| dt / max_substep_rotation) substeps when that exceeds
  // `substeps` (never fewer), at most max(max_substeps, substeps). 0 = fixed substeps.
  // At the rates of the accuracy study (~10 rad/s) it never engages.
  double max_substep_rotation = 0.05;  // rad per substep, 0 or [0.01, 1]; preset fast: 0.1
  int max_substeps = 256;              // [1, 100000]
  // Named presets: "default" (accuracy of docs/physics.md) and "fast" (training).
  // Throws std::invalid_argument naming the allowed names.
  static PhysicsOptions preset(const std::string& name);
  // The same for `model`: "default" takes the model's default_substeps when
  // set, and both take the model's substep_rotation (fast: twice it).
  static PhysicsOptions preset(const std::string& name, const ModelDescription& model);
  // Throws std::invalid_argument naming the field, the value and the allowed range.
  void validate() const;
};

struct Pose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // (w, x, y, z), unit
};

struct Twist {
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();   // m/s, inertial frame
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();  // rad/s, inertial frame
};

// Full state readout after a step. Fixed capacity: reading allocates nothing.
struct ArmState {
  double time = 0.0;
  Pose base;
  Twist base_twist;
  JointVector q;   // joint angles, rad (revolute joints only)
  JointVector dq;  // joint rates, rad/s
  Pose ee;         // distal end of the last link
  Twist ee_twist;
  int link_count = 0;
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxLinks> link_com;  // CoM of each link
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxLinks>
      link_proximal;                                                      // joint end of each link
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxLinks> link_distal;  // far end of each link
  Eigen::Vector3d linear_momentum = Eigen::Vector3d::Zero();              // kg·m/s
  Eigen::Vector3d angular_momentum = Eigen::Vector3d::Zero();  // kg·m²/s about the inertial origin
  double kinetic_energy = 0.0;                                 // J
};

// Initial condition for reset(): joint angles, and optionally joint rates and
// a base twist (for conservation tests). The base starts with its CoM at the
// origin and identity attitude (spec §1).
struct InitialState {
  JointVector q;
  JointVector dq;  // empty = zero
  Twist base_twist;
};

class Physics {
 public:
  Physics(const ModelDescription& model, const PhysicsOptions& options = {});
  ~Physics();
  Physics(const Physics&) = delete;
  Physics& operator=(const Physics&) = delete;
  Physics(Physics&&) noexcept;
  Physics& operator=(Physics&&) noexcept;

  const ModelDescription& model() const;
  const PhysicsOptions& options() const;
  int joint_count() const;

  // Puts the system in the given configuration at rest (or with the given
  // rates), time 0. Throws std::invalid_argument on a wrong joint count.
  void reset(const InitialState& initial);
  // Integrates one control step with the torques (N·m) held constant.
  // Torques are applied as given: limits are the caller's business; a
  // non-finite torque throws std::invalid_argument (nothing moves).
  // Before every ODE substep the state is checked: a non-finite value, or a
  // body turning more than kDivergedRotation rad in one substep (the motion
  // outran even max_substeps), stops the integration before ODE sees it
  // (ODE would abort the process). The state then stays at the last good
  // substep, diverged() turns true and further step() calls throw
  // std::logic_error until reset().
  void step(const JointVector& torques);
  bool diverged() const;
  // What ran away (body, rate, substep), empty unless diverged().
  const std::string& divergence_message() const;
  // ODE substeps used by the last step() (> options().substeps when the
  // adaptive split engaged).
  int last_substeps() const;
  static constexpr double kDivergedRotation = 1.5;  // rad per substep
  // Writes the current state; allocates nothing.
  void read_state(ArmState& out) const;
  ArmState state() const;
  // Largest hinge constraint violation now: the distance (m) between the
  // anchor points seen from the two bodies (ODE keeps it small via ERP).
  double constraint_violation() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Forward kinematics without simulation: link frames for a given base pose
// and joint angles (used for scenario draws and collision-free resets).
void forward_kinematics(const ModelDescription& model, const Pose& base, const JointVector& q,
                        ArmState& out);

}  // namespace freefloat::envs
