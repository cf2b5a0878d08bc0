#include "freefloat/bridge/mission.hpp"

#include "freefloat/common/number_list.hpp"

#include "csv_text.hpp"

#include "freefloat/bridge/workspace.hpp"

#include "freefloat/common/units.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace freefloat::bridge {
namespace {

Eigen::Isometry3d to_iso(const envs::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.orientation.normalized().toRotationMatrix();
  T.translation() = p.position;
  return T;
}

// The tumbling target of §7.4 at time t: constant drift in the inertial
// frame, constant body rates about the target's own roll/pitch/yaw axes;
// or the disturbance motion's displacement and rotation since its start.
Eigen::Isometry3d tumble(const Eigen::Isometry3d& T0, const TumbleOptions& o, double t) {
  Eigen::Isometry3d T = T0;
  if (!o.motion.empty()) {
    const Eigen::Isometry3d start = motion_pose_at(o.motion, o.motion.front().t);
    const Eigen::Isometry3d now = motion_pose_at(o.motion, o.motion.front().t + t);
    T.translation() += now.translation() - start.translation();
    T.linear() = T0.linear() * (start.linear().transpose() * now.linear());
    return T;
  }
  T.translation() += o.drift_m_s * t;
  const Eigen::Vector3d w = o.rates_deg_s * common::kRadPerDeg;
  if (w.norm() > 0.0) {
    T.linear() = T0.linear() * Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix();
  }
  return T;
}

Eigen::Isometry3d interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = (1.0 - s) * a.translation() + s * b.translation();
  T.linear() =
      Eigen::Quaterniond(a.linear()).slerp(s, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return T;
}

std::string num(double v) { return csv::short_number(v); }

std::string deg(double rad) { return num(rad / common::kRadPerDeg); }

// Why step k of the path cannot be followed: either continuing it would take
// a joint past its range end (the nearest in-range solution is then a branch
// or whole-turn jump), or the path itself is faster than the joints.
std::string cannot_follow(const std::vector<Eigen::Isometry3d>& path, std::size_t k,
                          const JointVector& previous, const PathStep& c, const JointLimits& lim,
                          double dt, double max_scale, const std::string& name) {
  std::string m =
      "mission: " + name + ": cannot follow the simulated path between simulation steps " +
      std::to_string(k - 1) + " and " + std::to_string(k) + " (t = " + num(double(k - 1) * dt) +
      " .. " + num(double(k) * dt) + " s; the simulated flange turns " +
      deg(orientation_error(path[k - 1], path[k])) + " deg and moves " +
      num(1000.0 * position_error(path[k - 1], path[k])) + " mm in that step): ";
  const int j = c.limiting_joint;
  // Appended, not "J" + to_string(): GCC 12 reports a false -Wrestrict there.
  std::string J = "J";
  J += std::to_string(j + 1);
  const double need = std::abs(c.q[j] - previous[j]) / dt;
  const std::string jump =
      J + " would move " + deg(c.q[j] - previous[j]) + " deg in " + num(dt * 1000.0) + " ms (" +
      deg(need) + " deg/s, " + num(need / lim.max_velocity[j]) + " x its " +
      deg(lim.max_velocity[j]) +
      " deg/s; the safety layer slows at most max_time_scale = " + num(max_scale) + " x)";
  if (c.has_unlimited && !within_position_limits(lim, c.unlimited) &&
      c.unlimited_move_time_s <= max_scale * dt) {
    int out = 0;
    for (int i = 0; i < kRobotJoints; ++i) {
      if (c.unlimited[i] < lim.lower[i] || c.unlimited[i] > lim.upper[i]) out = i;
    }
    m += "continuing it needs J" + std::to_string(out + 1) + " at " + deg(c.unlimited[out]) +
         " deg, outside its range [" + deg(lim.lower[out]) + ", " + deg(lim.upper[out]) +
         "] deg (the path has wound the joint up: e.g. a policy that spins the simulated wrist, "
         "see simulation.csv); the nearest solution inside the range is a jump: " +
         jump;
  } else {
    m += "the path is faster than the robot: " + jump;
  }
  return m + ". Nothing was sent";
}

// Refuses, before any IK search, a path that leaves the robot's reach
// (no analytic branch at all, limits aside), naming the first such step and
// its pose, and what to change.
void check_reach(const std::vector<Eigen::Isometry3d>& path, const Kinematics& robot,
                 const MissionOptions& options, const std::string& name) {
  if (!robot.model().has_opw) return;  // inverse() reports it per step instead
  std::size_t first = path.size(), count = 0;
  for (std::size_t k = 0; k < path.size(); ++k) {
    if (robot.inverse_analytic(path[k]).empty()) {
      if (first == path.size()) first = k;
      ++count;
    }
  }
  if (count == 0) return;
  const Eigen::Isometry3d& T = path[first];
  const Eigen::Vector3d rpy = T.linear().eulerAngles(2, 1, 0).reverse();  // R = Rz Ry Rx
  const bool a = name == "robot A";
  const bool mode2 = options.mode == EquivalenceMode::kBaseRelative;
  const std::string key = mode2 ? (a ? "robot_a_from_spacecraft" : "robot_b_from_spacecraft")
                                : (a ? "robot_a_base" : "robot_b_base");
  std::string m =
      "mission: " + name + ": the simulated path leaves the robot's reach at simulation step " +
      std::to_string(first) + " (t = " + num(double(first) * options.shaping.waypoint_dt_s) +
      " s; " + std::to_string(count) + " of " + std::to_string(path.size()) +
      " steps are out of reach): flange pose (" + num(T.translation().x()) + ", " +
      num(T.translation().y()) + ", " + num(T.translation().z()) + ") m, roll/pitch/yaw (" +
      deg(rpy.x()) + ", " + deg(rpy.y()) + ", " + deg(rpy.z()) +
      ") deg in the robot's base frame, " + num(T.translation().norm()) +
      " m from its base origin. ";
  if (mode2) {
    m += "Mode 2 follows the " + std::string(a ? "EE" : "target") +
         " relative to the spacecraft base, which recoils as the arm moves; move " + key +
         " in the testbed file, shorten the mission (--max-steps) or use mode 1";
  } else {
    m += "Check " + key + " in the testbed file places the simulated path inside the robot's reach";
  }
  throw MissionError(m + ". Nothing was sent");
}

struct Planned {
  RobotPlan plan;
  double approach_s = 0.0;  // approach duration before time scaling
};

Planned plan_robot_impl(const std::vector<Eigen::Isometry3d>& flange_path, const Kinematics& robot,
                        const JointVector& live, const MissionOptions& options,
                        const std::string& name, double approach_s, double min_scale) {
  if (flange_path.empty()) throw MissionError("mission: " + name + ": the simulated path is empty");
  Planned out;
  RobotPlan& plan = out.plan;
  plan.start = live;
  plan.waypoint_flange = flange_path;
  const JointLimits& lim = robot.model().limits;

  // IK per step along the path: the solution that continues from the
  // previous one (kinematics.hpp continue_path: branch continuity, J3/J4/J6
  // unwrapped by whole turns within their ranges). The first waypoint's
  // solution is chosen with the whole path in view: every solution of
  // step 0 is followed to the end, and the one whose path stays inside the
  // ranges at the lowest speed wins (e.g. the flipped wrist, J6 shifted
  // 180 deg, when the path turns the flange more than J6 can from the other).
  // A step the joints cannot make within max_time_scale x the 25 ms step at
  // their top speeds is refused, naming why.
  const double dt_w = options.shaping.waypoint_dt_s;
  const double max_scale = options.safety.max_time_scale;
  check_reach(flange_path, robot, options, name);
  IkResult first = robot.inverse(flange_path.front(), live, options.ik);
  if (!first) {
    throw MissionError("mission: " + name +
                       ": IK failed at simulation step 0 (t = 0 s): " + first.error +
                       ". Check the testbed transforms (configs/testbed/testbed.yaml) place the "
                       "simulated path inside the robot's reach");
  }
  struct Followed {
    std::vector<JointVector> q;
    std::size_t reached = 0;  // steps solved
    double worst = 0.0;       // largest move time / dt
    std::string error;
  };
  const auto follow = [&](const JointVector& start) {
    Followed f;
    f.q.reserve(flange_path.size());
    f.q.push_back(start);
    JointVector previous = start;
    for (std::size_t k = 1; k < flange_path.size(); ++k) {
      const PathStep c = robot.continue_path(flange_path[k], previous, options.ik);
      if (!c.ok) {
        f.error = "mission: " + name + ": IK failed at simulation step " + std::to_string(k) +
                  " (t = " + num(double(k) * dt_w) + " s): " + c.error +
                  ". Check the testbed transforms (configs/testbed/testbed.yaml) place the "
                  "simulated path inside the robot's reach";
        break;
      }
      if (c.move_time_s > max_scale * dt_w) {
        f.error =
            cannot_follow(flange_path, k, previous, c, robot.model().limits, dt_w, max_scale, name);
        break;
      }
      f.worst = std::max(f.worst, c.move_time_s / dt_w);
      f.q.push_back(c.q);
      previous = c.q;
    }
    f.reached = f.q.size();
    return f;
  };
  // The longest followed path wins; among complete ones the start nearest
  // the live position (the shortest approach, in time at top speed), then
  // the slowest path.
  const auto approach_time = [&](const JointVector& q) {
    return ((q - live).cwiseAbs().array() / lim.max_velocity.array()).maxCoeff();
  };
  Followed best;
  bool have = false;
  double best_approach = 0.0;
  for (const IkSolution& s : first.solutions) {
    Followed f = follow(s.q);
    const double t = approach_time(s.q);
    const bool better =
        !have || f.reached > best.reached ||
        (f.reached == best.reached &&
         (t < best_approach - 1e-9 || (t < best_approach + 1e-9 && f.worst < best.worst - 1e-9)));
    if (better) best_approach = t;
    if (better) {
      best = std::move(f);
      have = true;
    }
  }
  if (best.reached < flange_path.size()) throw MissionError(best.error);
  plan.waypoints = std::move(best.q);

  ShapingOptions shaping = options.shaping;
  shaping.approach_limits = lim;
  shaping.approach_s = std::max(shaping.approach_s, approach_s);
  // The stop after the last waypoint is planned for the rates as streamed,
  // i.e. after slowing by min_scale (docs/bridge.md "Trajectory shaping").
  shaping.stop_time_scale = std::max(1.0, min_scale);
  const SafetyLimits safe_limits = safety_limits(lim, options.safety_margin);
  JointTrajectory shaped;
  try {
    try {
      shaped = shape_trajectory(live, plan.waypoints, shaping);
    } catch (const ShapingRefused& refused) {
      // A stop that cannot end inside a range at full speed may well do so
      // at the speed the safety layer will slow this path to anyway (a fast
      // policy path typically is). That slowing is found on the path with
      // its ranges out of view (the stop then brakes gently, within the
      // rate limits), then the stop is planned for it; if the path needs no
      // slowing, or cannot be slowed enough, the refusal stands.
      if (min_scale > 1.0) throw;
      ShapingOptions probe = shaping;
      probe.approach_limits.lower.array() -= 1e3;
      probe.approach_limits.upper.array() += 1e3;
      SafetyLimits probe_limits = safe_limits;
      probe_limits.limits.lower.array() -= 1e3;
      probe_limits.limits.upper.array() += 1e3;
      double needed = 1.0;
      try {
        needed = enforce_limits(shape_trajectory(live, plan.waypoints, probe), live, probe_limits,
                                options.safety)
                     .time_scale;
      } catch (const SafetyError&) {
        throw refused;
      }
      if (!(needed > 1.0)) throw;
      min_scale = needed;
      shaping.stop_time_scale = needed;
      shaped = shape_trajectory(live, plan.waypoints, shaping);
    }
  } catch (const std::invalid_argument& e) {
    throw MissionError("mission: " + name + ": " + e.what());
  }
  out.approach_s = shaped.waypoint_time.front();
  const JointTrajectory original = shaped;
  if (min_scale > 1.0) shaped = time_scale(shaped, min_scale);
  SafeTrajectory safe;
  try {
    safe = enforce_limits(shaped, live, safe_limits, options.safety);
  } catch (const SafetyError& e) {
    throw MissionError("mission: " + name + ": " + e.what());
  }
  plan.trajectory = std::move(safe.trajectory);
  plan.time_scale = std::max(1.0, min_scale) * safe.time_scale;
  plan.peak_velocity_ratio = safe.peak_velocity_ratio;
  plan.peak_acceleration_ratio = safe.peak_acceleration_ratio;
  plan.peak_jerk_ratio = safe.peak_jerk_ratio;
  plan.path_start_sample = plan.trajectory.waypoint_sample.front();

  // What the simulation asks for at each sample's time (in the unscaled
  // timeline: t / time_scale), for verification.

  const double T_app = original.waypoint_time.front();
  const std::size_t n = flange_path.size();
  plan.expected_flange.resize(plan.trajectory.size());
  for (std::size_t k = 0; k < plan.trajectory.size(); ++k) {
    const double t = double(k) * plan.trajectory.cycle_s / plan.time_scale;
    const double u = (t - T_app) / dt_w;
    if (u <= 0.0) {
      plan.expected_flange[k] = flange_path.front();
    } else if (u >= double(n - 1)) {
      plan.expected_flange[k] = flange_path.back();
    } else {
      const auto i = static_cast<std::size_t>(u);
      plan.expected_flange[k] = interpolate(flange_path[i], flange_path[i + 1], u - double(i));
    }
  }
  return out;
}

}  // namespace

TargetEstimate parse_target_pose(const std::string& text) {
  std::string item;
  const std::optional<std::vector<double>> parsed = common::parse_number_list(text, &item);
  if (!parsed) {
    throw std::invalid_argument(
        "target pose '" + text + "': '" + item +
        "' is not a finite number; expected x,y,z,roll,pitch,yaw (m, rad), e.g. "
        "1.0950,0.1510,0.6384,0,0,0");
  }
  const std::vector<double>& v = *parsed;
  if (v.size() != 6) {
    throw std::invalid_argument("target pose '" + text + "' has " + std::to_string(v.size()) +
                                " values; expected 6: x,y,z,roll,pitch,yaw (m, rad)");
  }
  TargetEstimate t;
  t.position = Eigen::Vector3d(v[0], v[1], v[2]);
  t.rpy = Eigen::Vector3d(v[3], v[4], v[5]);
  return t;
}

SimulatedMission simulate_mission(const policy::Policy& policy, const TargetEstimate& target,
                                  const TestbedConfig& testbed, const MissionOptions& options) {
  if (!target.position.allFinite() || !target.rpy.allFinite()) {
    throw MissionError("mission: the target estimate is not finite");
  }
  envs::ScenarioConfig scenario;
  try {
    scenario = envs::load_scenario(options.scenario);
    if (!options.scenario_overrides.empty()) {
      envs::apply_scenario_overrides(scenario, options.scenario_overrides,
                                     "mission scenario_overrides");
    }
  } catch (const std::exception& e) {
    throw MissionError(std::string("mission: scenario: ") + e.what());
  }
  scenario = envs::evaluation_scenario(std::move(scenario));  // missions start where the spec does
  scenario.observation = options.observation;
  const auto fix = [](envs::Interval3& iv, const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) iv[static_cast<std::size_t>(i)] = {v[i], v[i]};
  };
  if (options.target_frame == TargetFrame::kInertial) {
    fix(scenario.target_position, target.position);
    fix(scenario.target_rpy, target.rpy);
  } else {
    // The EE's initial pose does not depend on the target: find it first.
    envs::Env probe(scenario);
    probe.reset(options.seed);
    const Eigen::Isometry3d T_T = to_iso(probe.arm_state().ee) * testbed.camera_in_ee *
                                  pose_from_xyz_rpy(target.position, target.rpy);
    fix(scenario.target_position, T_T.translation());
    scenario.target_orientation = Eigen::Quaterniond(T_T.linear());
    fix(scenario.target_rpy, Eigen::Vector3d::Zero());
  }

  SimulatedMission sim;
  sim.dt_s = options.shaping.waypoint_dt_s;
  try {
    envs::Env env(scenario);
    if (env.observation_size() != policy.observation_size() ||
        env.action_size() != policy.action_size()) {
      throw MissionError("mission: the policy takes " + std::to_string(policy.observation_size()) +
                         " observations and gives " + std::to_string(policy.action_size()) +
                         " actions, but scenario '" + scenario.name + "' has " +
                         std::to_string(env.observation_size()) + " and " +
                         std::to_string(env.action_size()) +
                         "; pass the scenario the policy was trained on");
    }
    const int steps = options.max_steps > 0 ? options.max_steps : scenario.episode_steps;
    Eigen::VectorXf obs(env.observation_size()), action(env.action_size());
    envs::StepInfo info;
    policy::PolicyWorkspace ws = policy.make_workspace(1);
    env.reset(options.seed, obs, info);
    const Eigen::Isometry3d T_T0 = to_iso(env.initial_conditions().target);
    const auto record = [&](int k) {
      sim.ee.push_back(to_iso(env.arm_state().ee));
      sim.base.push_back(to_iso(env.arm_state().base));
      sim.target.push_back(tumble(T_T0, options.tumble, double(k) * sim.dt_s));
    };
    record(0);
    sim.min_d = std::numeric_limits<double>::infinity();
    policy::Controller controller(policy);  // as trained: decisions held, feedback every step
    for (int k = 1; k <= steps && !info.terminated && !info.truncated; ++k) {
      controller.act(obs, action, ws);
      env.step(action, obs, info);
      record(k);
      sim.min_d = std::min(sim.min_d, info.terms.d);
      sim.final_d = info.terms.d;
      sim.final_theta = info.terms.theta;
      sim.success = info.terms.success;
    }
  } catch (const MissionError&) {
    throw;
  } catch (const std::exception& e) {
    throw MissionError(std::string("mission: simulation failed: ") + e.what());
  }
  return sim;
}

RobotPlan plan_robot(const std::vector<Eigen::Isometry3d>& flange_path, const Kinematics& robot,
                     const JointVector& live, const MissionOptions& options,
                     const std::string& robot_name) {
  return plan_robot_impl(flange_path, robot, live, options, robot_name, 0.0, 1.0).plan;
}

MissionPlan plan_mission(const policy::Policy& policy, const TargetEstimate& target,
                         const TestbedConfig& testbed, const Kinematics& robot_a,
                         const Kinematics& robot_b, const JointVector& live_a,
                         const JointVector& live_b, const MissionOptions& options) {
  return plan_mission(simulate_mission(policy, target, testbed, options), testbed, robot_a, robot_b,
                      live_a, live_b, options);
}

MissionPlan plan_mission(SimulatedMission simulation, const TestbedConfig& testbed,
                         const Kinematics& robot_a, const Kinematics& robot_b,
                         const JointVector& live_a, const JointVector& live_b,
                         const MissionOptions& options) {
  MissionPlan plan;
  plan.cycle_s = options.shaping.cycle_s;
  plan.simulation = std::move(simulation);
  const SimulatedMission& sim = plan.simulation;
  std::vector<Eigen::Isometry3d> path_a, path_b;
  for (std::size_t k = 0; k < sim.ee.size(); ++k) {
    path_a.push_back(robot_a_flange(testbed, options.mode, sim.ee[k], sim.base[k]));
    path_b.push_back(robot_b_flange(testbed, options.mode, sim.target[k], sim.base[k]));
  }
  // Both robots must stay in step (the capture is their relative motion):
  // the same approach duration and the same time scale for both.
  Planned a = plan_robot_impl(path_a, robot_a, live_a, options, "robot A", 0.0, 1.0);
  Planned b = plan_robot_impl(path_b, robot_b, live_b, options, "robot B", 0.0, 1.0);
  for (int round = 0; round < 5; ++round) {
    const double approach = std::max(a.approach_s, b.approach_s);
    const double scale = std::max(a.plan.time_scale, b.plan.time_scale);
    if (a.approach_s == b.approach_s && a.plan.time_scale == b.plan.time_scale) break;
    if (round == 4) {
      throw MissionError("mission: robots A and B could not be brought to a common time scale (A " +
                         num(a.plan.time_scale) + ", B " + num(b.plan.time_scale) + ")");
    }
    a = plan_robot_impl(path_a, robot_a, live_a, options, "robot A", approach, scale);
    b = plan_robot_impl(path_b, robot_b, live_b, options, "robot B", approach, scale);
  }
  plan.robot_a = std::move(a.plan);
  plan.robot_b = std::move(b.plan);
  try {
    plan.workspace = check_workspace(testbed, robot_a, robot_b, plan.robot_a.trajectory,
                                     plan.robot_b.trajectory);
  } catch (const SafetyError& e) {
    throw MissionError("mission: " + std::string(e.what()));
  }
  return plan;
}

}  // namespace freefloat::bridge
