// The capture mission of thesis §7.6 (spec §8): from the camera's estimate of
// the target pose and a trained policy, plan the joint streams of robots A
// and B (docs/bridge.md "Pipeline").
//
//   policy::Policy pol(policy::load_snapshot("policy.pb"));
//   TestbedConfig tb = load_testbed_config("configs/testbed/testbed.yaml");
//   Kinematics kin(load_robot_model(robot_model_path(tb)));
//   MissionOptions opt;                                   // mode 1, 8 ms, scenario "reach"
//   TargetEstimate est = parse_target_pose("1.0950,0.1510,0.6384,0,0,0");
//   MissionPlan plan = plan_mission(pol, est, tb, kin, kin, live_a, live_b, opt);
//   stream(plan.robot_a.trajectory.position, plan.robot_a.trajectory.cycle_s);
//
// Steps: (1) the scenario's target is replaced by the estimate and the policy
// runs deterministically in the simulated environment (envs::Env, as
// `freefloat evaluate` does), recording per control step the EE, base and
// target poses; the target then tumbles (§7.4: drift -0.01 m/s along x,
// 0.28, 2.8, 0.28 °/s about its roll, pitch, yaw axes; or the motion the
// disturbance model made of robot B's F/T readings, TumbleOptions::motion). (2) Both paths go
// through kinematic equivalence (equivalence.hpp) to flange poses of robots
// A and B. (3) A reach check of the whole path, then IK along it
// (kinematics.hpp continue_path: branch continuity, whole-turn unwrapping;
// the first solution chosen so the whole path stays in the joint ranges),
// refusing what the joints cannot follow. (4) Shaping into controller cycles from
// the live position (trajectory.hpp). (5) The safety layer (safety.hpp):
// slowed if needed, refused otherwise. Any failure throws MissionError
// naming the step, the robot and the cause; a plan is only returned whole.
#pragma once

#include "freefloat/bridge/disturbance.hpp"
#include "freefloat/bridge/equivalence.hpp"
#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/safety.hpp"
#include "freefloat/bridge/trajectory.hpp"
#include "freefloat/bridge/workspace.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/policy/policy.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::bridge {

class MissionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The camera's estimate: x, y, z (m), roll, pitch, yaw (rad).
struct TargetEstimate {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy = Eigen::Vector3d::Zero();
};
// "x,y,z,roll,pitch,yaw" (six finite numbers, m and rad). Throws
// std::invalid_argument quoting the text and saying what is expected.
TargetEstimate parse_target_pose(const std::string& text);

enum class TargetFrame {
  // The estimate is in the simulation's inertial frame; its roll/pitch/yaw
  // turn the scenario's nominal target attitude (in the target's own frame,
  // as scenario target_rpy does), so (0, 0, 0) is the attitude trained on.
  kInertial,
  // The estimate is in the camera frame (TestbedConfig::camera_in_ee, at the
  // EE's initial pose): T_T = T_EE(0) · camera_in_ee · pose(estimate).
  kCamera,
};

struct TumbleOptions {
  Eigen::Vector3d drift_m_s{-0.01, 0.0, 0.0};    // inertial frame
  Eigen::Vector3d rates_deg_s{0.28, 2.8, 0.28};  // about the target's roll, pitch, yaw axes
  // The disturbance model's motion (disturbance.hpp: `bridge disturbance
  // --out`, read_motion_csv) in place of the constant drift and rates when
  // not empty: mission time 0 is its first sample, and the target moves by
  // that sample's displacement (lab axes) and turns by its rotation (the
  // target's own axes); held at the last sample after it ends.
  std::vector<MotionSample> motion;
};

struct MissionOptions {
  std::string scenario = "reach";  // envs scenario (name or file) the policy was trained on
  std::string scenario_overrides;  // YAML override text (envs::apply_scenario_overrides), optional
  // The learning features the policy reads (docs/observation.md); set from
  // its snapshot with envs::observation_options_of(metadata.observation_names).
  envs::ObservationOptions observation;
  EquivalenceMode mode = EquivalenceMode::kInertial;
  TargetFrame target_frame = TargetFrame::kInertial;
  int max_steps = 0;       // simulated control steps; 0 = the scenario's episode length
  std::uint64_t seed = 0;  // env reset seed (initial joint draw of random scenarios)
  TumbleOptions tumble;
  ShapingOptions shaping;       // cycle_s here (0.008 or 0.004); approach_limits set from the robot
  double safety_margin = 0.05;  // >= 0.05
  SafetyOptions safety;
  IkOptions ik;
};

// What the simulation produced, per control step k = 0..steps (k = 0 after reset).
struct SimulatedMission {
  double dt_s = 0.025;
  std::vector<Eigen::Isometry3d> ee;      // T_EE, inertial frame
  std::vector<Eigen::Isometry3d> base;    // T_S, inertial frame
  std::vector<Eigen::Isometry3d> target;  // T_T (tumbling), inertial frame
  bool success = false;                   // the env's success flag at the last step
  double final_d = 0.0;                   // m
  double final_theta = 0.0;               // rad
  double min_d = 0.0;                     // m
};

// Runs the policy as described above (step 1). Throws MissionError if the
// policy does not fit the scenario (sizes named) or the env fails.
SimulatedMission simulate_mission(const policy::Policy& policy, const TargetEstimate& target,
                                  const TestbedConfig& testbed, const MissionOptions& options);

struct RobotPlan {
  JointVector start = JointVector::Zero();  // the live position the plan starts from
  // Per simulated step: the flange pose IK solved for (robot base frame) and its solution.
  std::vector<Eigen::Isometry3d> waypoint_flange;
  std::vector<JointVector> waypoints;
  // The safe controller-cycle stream (possibly slowed: time_scale >= 1).
  JointTrajectory trajectory;
  double time_scale = 1.0;
  double peak_velocity_ratio = 0.0;  // of the safety limits (margin included)
  double peak_acceleration_ratio = 0.0;
  double peak_jerk_ratio = 0.0;
  // Per sample: the flange pose the simulation asks for at that sample's time
  // (interpolated between waypoints; held at the first before the path starts).
  std::vector<Eigen::Isometry3d> expected_flange;
  std::size_t path_start_sample = 0;  // first sample of the simulated path (after the approach)
};

struct MissionPlan {
  SimulatedMission simulation;
  RobotPlan robot_a;  // gripper + camera, follows the EE
  RobotPlan robot_b;  // target mock-up, follows the tumbling target
  double cycle_s = 0.008;
  WorkspaceCheck workspace;  // both trajectories against the testbed's keep-out and separation
};

// Steps 1-5. live_a/live_b: the robots' live positions (rad, our
// convention), read from the controllers' first status (or the config's
// home for a dry run). Throws MissionError (IK failure with its residual,
// a refused trajectory with the safety layer's reason, a keep-out box
// entered or the robots too close: workspace.hpp).
MissionPlan plan_mission(const policy::Policy& policy, const TargetEstimate& target,
                         const TestbedConfig& testbed, const Kinematics& robot_a,
                         const Kinematics& robot_b, const JointVector& live_a,
                         const JointVector& live_b, const MissionOptions& options);

// Steps 2-5 from a simulation already run (simulate_mission), e.g. to keep
// the simulated path for the record when planning fails.
MissionPlan plan_mission(SimulatedMission simulation, const TestbedConfig& testbed,
                         const Kinematics& robot_a, const Kinematics& robot_b,
                         const JointVector& live_a, const JointVector& live_b,
                         const MissionOptions& options);

// Steps 2-5 for one robot from flange poses already mapped (e.g. to replay a path).
RobotPlan plan_robot(const std::vector<Eigen::Isometry3d>& flange_path, const Kinematics& robot,
                     const JointVector& live, const MissionOptions& options,
                     const std::string& robot_name);

}  // namespace freefloat::bridge
