#include "freefloat/envs/physics.hpp"

#include "chain.hpp"
#include "freefloat/common/number_text.hpp"
#include "ode_runtime.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

namespace freefloat::envs {

namespace {

Eigen::Matrix3d rotation_of(dBodyID b) {
  const dReal* r = dBodyGetRotation(b);  // 3x4, row-major
  Eigen::Matrix3d m;
  m << r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10];
  return m;
}
Eigen::Quaterniond quaternion_of(dBodyID b) {
  const dReal* q = dBodyGetQuaternion(b);
  return {q[0], q[1], q[2], q[3]};
}
Eigen::Vector3d vec3(const dReal* v) { return {v[0], v[1], v[2]}; }

}  // namespace

PhysicsOptions PhysicsOptions::preset(const std::string& name) {
  PhysicsOptions o;
  if (name == "default") return o;
  if (name == "fast") {
    o.substeps = 4;
    o.max_substep_rotation = 0.1;
    return o;
  }
  throw std::invalid_argument("unknown physics preset '" + name + "'; allowed: default, fast");
}

PhysicsOptions PhysicsOptions::preset(const std::string& name, const ModelDescription& model) {
  PhysicsOptions o = preset(name);
  if (name == "default" && model.default_substeps > 0) o.substeps = model.default_substeps;
  if (model.substep_rotation > 0.0) {
    o.max_substep_rotation = (name == "fast" ? 2.0 : 1.0) * model.substep_rotation;
  }
  return o;
}

void PhysicsOptions::validate() const {
  if (!(control_dt > 0.0) || !std::isfinite(control_dt) || control_dt > 10.0) {
    throw std::invalid_argument("physics control_dt = " + common::short_number(control_dt) +
                                " s is invalid; allowed: (0, 10] s");
  }
  if (substeps < 1 || substeps > 100000) {
    throw std::invalid_argument("physics substeps = " + std::to_string(substeps) +
                                " is invalid; allowed: 1 to 100000");
  }
  if (!(erp >= 0.0 && erp <= 1.0)) {
    throw std::invalid_argument("physics erp = " + common::short_number(erp) +
                                " is invalid; allowed: [0, 1]");
  }
  if (!(max_substep_rotation == 0.0 ||
        (max_substep_rotation >= 0.01 && max_substep_rotation <= 1.0))) {
    throw std::invalid_argument(
        "physics max_substep_rotation = " + common::short_number(max_substep_rotation) +
        " rad is invalid; allowed: 0 (fixed substeps) or [0.01, 1]");
  }
  if (max_substeps < 1 || max_substeps > 100000) {
    throw std::invalid_argument("physics max_substeps = " + std::to_string(max_substeps) +
                                " is invalid; allowed: 1 to 100000");
  }
  if (!(cfm >= 0.0) || !std::isfinite(cfm)) {
    throw std::invalid_argument("physics cfm = " + common::short_number(cfm) +
                                " is invalid; allowed: >= 0");
  }
}

struct Physics::Impl {
  ModelDescription model;
  PhysicsOptions options;
  detail::Chain chain;
  dWorldID world = nullptr;
  // ODE 0.16 steps every world through one shared default threading
  // implementation, so dWorldStep on two worlds from two threads at once can
  // abort ("current_job->m_prev_job_next_ptr == NULL"). Each world gets its own.
  dThreadingImplementationID threading = nullptr;
  std::array<dBodyID, detail::kMaxParts> body{};  // per group
  std::array<dJointID, kMaxJoints> joint{};
  JointVector q;            // unwrapped joint angles, updated after each control step
  JointVector last_torque;  // torque of the previous control step (0 after reset)
  // Body velocities after the last and the second-to-last substep (ODE's
  // staggered, half-substep-early values), for the leapfrog readout and the
  // extrapolated gyroscopic term.
  std::array<Eigen::Vector3d, detail::kMaxParts> v_last{}, w_last{}, v_prev{}, w_prev{};
  long step_count = 0;
  int current_substeps = 1;  // substeps of the last control step (the leapfrog spacing)
  bool diverged = false;
  std::string divergence;

  Impl(const ModelDescription& m, const PhysicsOptions& o) : model(m), options(o) {
    options.validate();
    chain = detail::build_chain(model);
    detail::ensure_ode_ready();
    world = dWorldCreate();
    threading = dThreadingAllocateSelfThreadedImplementation();
    dWorldSetStepThreadingImplementation(world, dThreadingImplementationGetFunctions(threading),
                                         threading);
    dWorldSetGravity(world, 0.0, 0.0, 0.0);
    dWorldSetERP(world, options.erp);
    dWorldSetCFM(world, options.cfm);
    dWorldSetAutoDisableFlag(world, 0);
    dWorldSetLinearDamping(world, 0.0);
    dWorldSetAngularDamping(world, 0.0);
    dWorldSetMaxAngularSpeed(world, dInfinity);

    // Bodies at the home configuration: every group frame has identity
    // orientation, its origin at the group CoM (ODE needs the CoM at the body origin).
    for (int g = 0; g < chain.group_count; ++g) {
      dBodyID b = dBodyCreate(world);
      const int root = chain.root_part_of_group[g];
      const Eigen::Vector3d com = home_part_position(root) - chain.offset[root];
      dBodySetPosition(b, com.x(), com.y(), com.z());
      dMass mass;
      const Eigen::Matrix3d& I = chain.group_inertia[g];
      dMassSetParameters(&mass, chain.group_mass[g], 0.0, 0.0, 0.0, I(0, 0), I(1, 1), I(2, 2),
                         I(0, 1), I(0, 2), I(1, 2));
      dBodySetMass(b, &mass);
      dBodySetGyroscopicMode(b, options.gyroscopic == Gyroscopic::kOde ? 1 : 0);
      dBodySetFiniteRotationMode(b, options.finite_rotation ? 1 : 0);
      dBodySetFiniteRotationAxis(b, 0.0, 0.0, 0.0);
      body[g] = b;
    }
    if (model.base.fixed) dBodySetKinematic(body[0]);  // welded to the world: exact, no drift

    for (int j = 0; j < chain.joint_count; ++j) {
      const int k = chain.part_of_joint[j];
      const dBodyID child = body[chain.group_of_part[k]];
      const dBodyID parent = body[chain.group_of_part[k - 1]];
      dJointID h = dJointCreateHinge(world, nullptr);
      // Child first: dJointAddHingeTorque then drives the child positively
      // about the axis (and the parent with the reaction).
      dJointAttach(h, child, parent);
      const Eigen::Vector3d anchor =
          home_part_position(k) - Eigen::Vector3d(0, 0, chain.half_length[k]);
      dJointSetHingeAnchor(h, anchor.x(), anchor.y(), anchor.z());
      const Eigen::Vector3d& a = chain.axis[k];
      dJointSetHingeAxis(h, a.x(), a.y(), a.z());
      joint[j] = h;
    }
    q = JointVector::Zero(chain.joint_count);
  }

  ~Impl() {
    if (world != nullptr) {
      dWorldSetStepThreadingImplementation(world, nullptr, nullptr);
      dWorldDestroy(world);  // destroys its bodies and joints
    }
    if (threading != nullptr) dThreadingFreeImplementation(threading);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  Eigen::Vector3d home_part_position(int k) const {
    double z = chain.mount.z();
    if (k == 0) return Eigen::Vector3d::Zero();
    for (int i = 1; i < k; ++i) z += 2.0 * chain.half_length[i];
    return {0.0, 0.0, z + chain.half_length[k]};
  }

  void reset(const InitialState& init) {
    const int n = chain.joint_count;
    if (init.q.size() != n) {
      throw std::invalid_argument("Physics::reset: " + std::to_string(init.q.size()) +
                                  " joint angles given, model '" + model.name + "' has " +
                                  std::to_string(n) + " revolute joints");
    }
    if (init.dq.size() != 0 && init.dq.size() != n) {
      throw std::invalid_argument("Physics::reset: " + std::to_string(init.dq.size()) +
                                  " joint rates given, model '" + model.name + "' has " +
                                  std::to_string(n) + " revolute joints (or give none for rest)");
    }
    if (!init.q.allFinite() || !init.dq.allFinite() || !init.base_twist.linear.allFinite() ||
        !init.base_twist.angular.allFinite()) {
      throw std::invalid_argument("Physics::reset: non-finite initial state");
    }
    if (model.base.fixed && (init.base_twist.linear.squaredNorm() > 0.0 ||
                             init.base_twist.angular.squaredNorm() > 0.0)) {
      throw std::invalid_argument("Physics::reset: model '" + model.name +
                                  "' has a fixed base; the base twist must be zero");
    }
    detail::ensure_ode_ready();
    detail::PartPoses poses;
    detail::part_poses(chain, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), init.q, poses);

    // Velocities by the same recursion: omega and the velocity of the
    // current joint point, part by part.
    std::array<Eigen::Vector3d, detail::kMaxParts> omega{};
    std::array<Eigen::Vector3d, detail::kMaxParts> vel{};  // of each part frame origin
    omega[0] = init.base_twist.angular;
    vel[0] = init.base_twist.linear;
    for (int k = 1; k < chain.part_count; ++k) {
      const int j = chain.joint_of_part[k];
      const Eigen::Vector3d joint_point =
          poses.position[k] - poses.rotation[k].col(2) * chain.half_length[k];
      const Eigen::Vector3d v_joint =
          vel[k - 1] + omega[k - 1].cross(joint_point - poses.position[k - 1]);
      omega[k] = omega[k - 1];
      if (j >= 0 && init.dq.size() == n) {
        omega[k] += poses.rotation[k - 1] * chain.axis[k] * init.dq[j];
      }
      vel[k] = v_joint + omega[k].cross(poses.position[k] - joint_point);
    }
    for (int g = 0; g < chain.group_count; ++g) {
      const int root = chain.root_part_of_group[g];
      const Eigen::Matrix3d& R = poses.rotation[root];
      const Eigen::Vector3d p = poses.position[root] - R * chain.offset[root];
      const Eigen::Vector3d v = vel[root] + omega[root].cross(p - poses.position[root]);
      const Eigen::Quaterniond quat(R);
      const dReal dq4[4] = {quat.w(), quat.x(), quat.y(), quat.z()};
      dBodyID b = body[g];
      dBodySetPosition(b, p.x(), p.y(), p.z());
      dBodySetQuaternion(b, dq4);
      dBodySetLinearVel(b, v.x(), v.y(), v.z());
      dBodySetAngularVel(b, omega[root].x(), omega[root].y(), omega[root].z());
      dBodySetForce(b, 0, 0, 0);
      dBodySetTorque(b, 0, 0, 0);
    }
    q = init.q;
    last_torque = JointVector::Zero(n);
    save_velocities();
    v_prev = v_last;
    w_prev = w_last;
    if (options.leapfrog && has_velocity()) start_leapfrog();
    step_count = 0;
    current_substeps = options.substeps;
    diverged = false;
    divergence.clear();
  }

  // Raw joint angle in [-pi, pi] from the relative orientation of the two bodies.
  double raw_angle(int j) const {
    const int k = chain.part_of_joint[j];
    const Eigen::Quaterniond rel = quaternion_of(body[chain.group_of_part[k - 1]]).conjugate() *
                                   quaternion_of(body[chain.group_of_part[k]]);
    double s = rel.vec().dot(chain.axis[k]);
    double c = rel.w();
    if (c < 0.0) {
      s = -s;
      c = -c;
    }
    return 2.0 * std::atan2(s, c);
  }

  // Implicit gyroscopic torque (backward Euler on Euler's equations, one
  // Newton step, as in Bullet): the explicit w x Iw of ODE adds energy and
  // goes unstable for bodies with very unequal moments (the thin links).
  void add_implicit_gyroscopic(double h) {
    for (int g = 0; g < chain.group_count; ++g) {
      if (g == 0 && model.base.fixed) continue;
      const dBodyID b = body[g];
      const Eigen::Matrix3d R = rotation_of(b);
      const Eigen::Vector3d w = R.transpose() * vec3(dBodyGetAngularVel(b));  // body frame
      const Eigen::Matrix3d& I = chain.group_inertia[g];
      const Eigen::Vector3d Iw = I * w;
      const Eigen::Vector3d f = h * w.cross(Iw);
      Eigen::Matrix3d skew_w, skew_Iw;
      skew_w << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
      skew_Iw << 0, -Iw.z(), Iw.y(), Iw.z(), 0, -Iw.x(), -Iw.y(), Iw.x(), 0;
      const Eigen::Matrix3d J = I + h * (skew_w * I - skew_Iw);
      const Eigen::Vector3d dw = -J.partialPivLu().solve(f);
      const Eigen::Vector3d torque = R * (I * dw) / h;
      dBodyAddTorque(b, torque.x(), torque.y(), torque.z());
    }
  }

  bool has_velocity() const {
    for (int g = 0; g < chain.group_count; ++g) {
      if (v_last[g].squaredNorm() > 0.0 || w_last[g].squaredNorm() > 0.0) return true;
    }
    return false;
  }

  // Leapfrog needs the velocity half a substep before t = 0. From rest the
  // torque half-kick gives it exactly; with initial velocities the
  // velocity-dependent accelerations a0 (gyroscopic, centripetal through the
  // hinges) are measured by one torque-free trial substep, undone, and the
  // start velocity set to v0 - h/2 a0 (without this the error is first order).
  void start_leapfrog() {
    const double h = options.control_dt / options.substeps;
    std::array<Eigen::Vector3d, detail::kMaxParts> pos, v0, w0;
    std::array<Eigen::Quaterniond, detail::kMaxParts> att;
    for (int g = 0; g < chain.group_count; ++g) {
      pos[g] = vec3(dBodyGetPosition(body[g]));
      att[g] = quaternion_of(body[g]);
      v0[g] = v_last[g];
      w0[g] = w_last[g];
    }
    if (options.gyroscopic == Gyroscopic::kImplicit) add_implicit_gyroscopic(h);
    if (options.gyroscopic == Gyroscopic::kExtrapolated) add_extrapolated_gyroscopic();
    dWorldStep(world, h);
    for (int g = 0; g < chain.group_count; ++g) {
      const Eigen::Vector3d av = (vec3(dBodyGetLinearVel(body[g])) - v0[g]) / h;
      const Eigen::Vector3d aw = (vec3(dBodyGetAngularVel(body[g])) - w0[g]) / h;
      const Eigen::Vector3d v = v0[g] - 0.5 * h * av;
      const Eigen::Vector3d w = w0[g] - 0.5 * h * aw;
      const dReal q4[4] = {att[g].w(), att[g].x(), att[g].y(), att[g].z()};
      dBodySetPosition(body[g], pos[g].x(), pos[g].y(), pos[g].z());
      dBodySetQuaternion(body[g], q4);
      dBodySetLinearVel(body[g], v.x(), v.y(), v.z());
      dBodySetAngularVel(body[g], w.x(), w.y(), w.z());
      dBodySetForce(body[g], 0, 0, 0);
      dBodySetTorque(body[g], 0, 0, 0);
      v_last[g] = v;
      w_last[g] = w;
      v_prev[g] = v - h * av;
      w_prev[g] = w - h * aw;
    }
  }

  void save_velocities() {
    v_prev = v_last;
    w_prev = w_last;
    for (int g = 0; g < chain.group_count; ++g) {
      v_last[g] = vec3(dBodyGetLinearVel(body[g]));
      w_last[g] = vec3(dBodyGetAngularVel(body[g]));
    }
  }

  void add_extrapolated_gyroscopic() {
    for (int g = 0; g < chain.group_count; ++g) {
      if (g == 0 && model.base.fixed) continue;
      const Eigen::Vector3d w = 1.5 * w_last[g] - 0.5 * w_prev[g];
      const Eigen::Matrix3d R = rotation_of(body[g]);
      const Eigen::Vector3d torque = -w.cross(R * (chain.group_inertia[g] * (R.transpose() * w)));
      dBodyAddTorque(body[g], torque.x(), torque.y(), torque.z());
    }
  }

  // Fastest body rate now (rad/s), from the leapfrog estimate at the step boundary.
  double fastest_rate() const {
    double r = 0.0;
    for (int g = 0; g < chain.group_count; ++g) {
      r = std::max(r, (1.5 * w_last[g] - 0.5 * w_prev[g]).norm());
    }
    return r;
  }

  // Relative rate of joint j now (rad/s), for unwrapping fast joints.
  double joint_rate(int j) const {
    const int k = chain.part_of_joint[j];
    const int gc = chain.group_of_part[k];
    const int gp = chain.group_of_part[k - 1];
    dVector3 a;
    dJointGetHingeAxis(joint[j], a);
    const Eigen::Vector3d w = 1.5 * (w_last[gc] - w_last[gp]) - 0.5 * (w_prev[gc] - w_prev[gp]);
    return w.dot(vec3(a));
  }

  // Substeps for the next control step (PhysicsOptions::max_substep_rotation).
  int substeps_for_next_step() const {
    if (options.max_substep_rotation <= 0.0) return options.substeps;
    const double need =
        std::ceil(fastest_rate() * options.control_dt / options.max_substep_rotation);
    if (!(need > options.substeps)) return options.substeps;  // also for NaN: the guard reports it
    const int cap = std::max(options.max_substeps, options.substeps);
    return need >= cap ? cap : static_cast<int>(need);
  }

  // Leapfrog keeps the velocities half a substep early. When the substep
  // changes from h_old to h, move them along the velocity's own slope
  // (second order) to half of the new substep before the boundary.
  void respace_leapfrog(int from, int to) {
    const double h_old = options.control_dt / from;
    const double h = options.control_dt / to;
    for (int g = 0; g < chain.group_count; ++g) {
      if (g == 0 && model.base.fixed) continue;
      const Eigen::Vector3d av = (v_last[g] - v_prev[g]) / h_old;
      const Eigen::Vector3d aw = (w_last[g] - w_prev[g]) / h_old;
      v_last[g] += 0.5 * (h_old - h) * av;
      w_last[g] += 0.5 * (h_old - h) * aw;
      v_prev[g] = v_last[g] - h * av;
      w_prev[g] = w_last[g] - h * aw;
      dBodySetLinearVel(body[g], v_last[g].x(), v_last[g].y(), v_last[g].z());
      dBodySetAngularVel(body[g], w_last[g].x(), w_last[g].y(), w_last[g].z());
    }
  }

  // True when the bodies can safely go into dWorldStep(h); otherwise records why.
  bool state_is_sane(double h, int substep) {
    for (int g = 0; g < chain.group_count; ++g) {
      const dBodyID b = body[g];
      const Eigen::Vector3d p = vec3(dBodyGetPosition(b));
      const dReal* q4 = dBodyGetQuaternion(b);
      const Eigen::Vector3d v = vec3(dBodyGetLinearVel(b));
      const Eigen::Vector3d w = vec3(dBodyGetAngularVel(b));
      const bool finite = p.allFinite() && v.allFinite() && w.allFinite() && std::isfinite(q4[0]) &&
                          std::isfinite(q4[1]) && std::isfinite(q4[2]) && std::isfinite(q4[3]);
      const double turn = w.norm() * h;
      if (finite && turn <= Physics::kDivergedRotation) continue;
      const std::string who = g == 0 ? std::string("the base")
                                     : "body " + std::to_string(g) + " (" + group_name(g) + ")";
      divergence =
          "model '" + model.name + "': the motion ran away at t = " +
          common::short_number(static_cast<double>(step_count) * options.control_dt) +
          " s, substep " + std::to_string(substep + 1) + " of " + std::to_string(current_substeps) +
          ": " + who +
          (finite ? " turns " + common::short_number(turn) + " rad per substep (|w| = " +
                        common::short_number(w.norm()) + " rad/s, h = " + common::short_number(h) +
                        " s; allowed <= " + common::short_number(Physics::kDivergedRotation) + ")"
                  : " has a non-finite state") +
          "; the integration stopped there. Raise max_substeps (or substeps), or keep "
          "the torques from spinning a light link up for this long";
      return false;
    }
    return true;
  }

  std::string group_name(int g) const {
    for (int k = 1; k < chain.part_count; ++k) {
      if (chain.group_of_part[k] == g) return model.links[k - 1].name;
    }
    return "?";
  }

  void step(const JointVector& u) {
    const int n = chain.joint_count;
    if (u.size() != n) {
      throw std::invalid_argument("Physics::step: " + std::to_string(u.size()) +
                                  " torques given, model '" + model.name + "' has " +
                                  std::to_string(n) + " revolute joints");
    }
    for (int j = 0; j < n; ++j) {
      if (!std::isfinite(u[j])) {
        throw std::invalid_argument("Physics::step: torque " + std::to_string(j + 1) + " = " +
                                    common::short_number(u[j]) + " N·m is not finite (model '" +
                                    model.name + "')");
      }
    }
    if (diverged) {
      throw std::logic_error("Physics::step: the simulation diverged (" + divergence +
                             "); call reset() first");
    }
    detail::ensure_ode_ready();
    const int substeps = substeps_for_next_step();
    if (options.leapfrog && substeps != current_substeps) {
      respace_leapfrog(current_substeps, substeps);
    }
    current_substeps = substeps;
    // Unwrapping needs the angle travelled, which exceeds pi per control step
    // above ~125 rad/s: predict it from the rates at both ends.
    JointVector rate0(n);
    for (int j = 0; j < n; ++j) rate0[j] = joint_rate(j);
    const double h = options.control_dt / substeps;
    for (int s = 0; s < substeps; ++s) {
      if (!state_is_sane(h, s)) {
        diverged = true;
        break;
      }
      if (s == 0 && options.leapfrog) {
        for (int j = 0; j < n; ++j) dJointAddHingeTorque(joint[j], 0.5 * (last_torque[j] + u[j]));
      } else {
        for (int j = 0; j < n; ++j) dJointAddHingeTorque(joint[j], u[j]);
      }
      if (options.gyroscopic == Gyroscopic::kImplicit) add_implicit_gyroscopic(h);
      if (options.gyroscopic == Gyroscopic::kExtrapolated) add_extrapolated_gyroscopic();
      dWorldStep(world, h);
      save_velocities();
    }
    last_torque = u;
    for (int j = 0; j < n; ++j) {
      const double predicted = q[j] + 0.5 * (rate0[j] + joint_rate(j)) * options.control_dt;
      q[j] = predicted + std::remainder(raw_angle(j) - predicted, 2.0 * std::numbers::pi);
    }
    ++step_count;
  }

  void read_state(ArmState& out) const {
    detail::PartPoses poses;
    std::array<Eigen::Vector3d, detail::kMaxParts> omega;
    std::array<Eigen::Vector3d, detail::kMaxParts> vel;  // of each part frame origin
    Eigen::Vector3d P = Eigen::Vector3d::Zero();
    Eigen::Vector3d L = Eigen::Vector3d::Zero();
    double ke = 0.0;
    std::array<Eigen::Matrix3d, detail::kMaxParts> group_R;
    std::array<Eigen::Vector3d, detail::kMaxParts> group_p, group_v, group_w;
    for (int g = 0; g < chain.group_count; ++g) {
      const dBodyID b = body[g];
      group_R[g] = quaternion_of(b).normalized().toRotationMatrix();
      group_p[g] = vec3(dBodyGetPosition(b));
      if (options.leapfrog) {
        group_v[g] = 1.5 * v_last[g] - 0.5 * v_prev[g];
        group_w[g] = 1.5 * w_last[g] - 0.5 * w_prev[g];
      } else {
        group_v[g] = v_last[g];
        group_w[g] = w_last[g];
      }
      const double m = chain.group_mass[g];
      const Eigen::Matrix3d Iw = group_R[g] * chain.group_inertia[g] * group_R[g].transpose();
      P += m * group_v[g];
      L += m * group_p[g].cross(group_v[g]) + Iw * group_w[g];
      ke += 0.5 * m * group_v[g].squaredNorm() + 0.5 * group_w[g].dot(Iw * group_w[g]);
    }
    for (int k = 0; k < chain.part_count; ++k) {
      const int g = chain.group_of_part[k];
      poses.rotation[k] = group_R[g];
      poses.position[k] = group_p[g] + group_R[g] * chain.offset[k];
      omega[k] = group_w[g];
      vel[k] = group_v[g] + group_w[g].cross(poses.position[k] - group_p[g]);
    }
    detail::write_kinematics(chain, poses, q, out);
    out.time = static_cast<double>(step_count) * options.control_dt;
    out.base_twist.linear = vel[0];
    out.base_twist.angular = omega[0];
    out.dq.resize(chain.joint_count);
    for (int j = 0; j < chain.joint_count; ++j) {
      const int k = chain.part_of_joint[j];
      out.dq[j] = (poses.rotation[k - 1] * chain.axis[k]).dot(omega[k] - omega[k - 1]);
    }
    const int last = chain.part_count - 1;
    out.ee_twist.angular = omega[last];
    out.ee_twist.linear = vel[last] + omega[last].cross(out.ee.position - poses.position[last]);
    out.linear_momentum = P;
    out.angular_momentum = L;
    out.kinetic_energy = ke;
  }
};

Physics::Physics(const ModelDescription& model, const PhysicsOptions& options)
    : impl_(std::make_unique<Impl>(model, options)) {
  reset(InitialState{JointVector::Zero(impl_->chain.joint_count), {}, {}});
}
Physics::~Physics() = default;
Physics::Physics(Physics&&) noexcept = default;
Physics& Physics::operator=(Physics&&) noexcept = default;

const ModelDescription& Physics::model() const { return impl_->model; }
const PhysicsOptions& Physics::options() const { return impl_->options; }
int Physics::joint_count() const { return impl_->chain.joint_count; }
void Physics::reset(const InitialState& initial) { impl_->reset(initial); }
void Physics::step(const JointVector& torques) { impl_->step(torques); }
bool Physics::diverged() const { return impl_->diverged; }
const std::string& Physics::divergence_message() const { return impl_->divergence; }
int Physics::last_substeps() const { return impl_->current_substeps; }
void Physics::read_state(ArmState& out) const { impl_->read_state(out); }
double Physics::constraint_violation() const {
  double worst = 0.0;
  for (int j = 0; j < impl_->chain.joint_count; ++j) {
    dVector3 a1, a2;
    dJointGetHingeAnchor(impl_->joint[j], a1);
    dJointGetHingeAnchor2(impl_->joint[j], a2);
    worst = std::max(worst, (vec3(a1) - vec3(a2)).norm());
  }
  return worst;
}
ArmState Physics::state() const {
  ArmState s;
  impl_->read_state(s);
  return s;
}

}  // namespace freefloat::envs
