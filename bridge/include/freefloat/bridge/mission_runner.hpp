// One capture mission end to end, as `freefloat bridge` and `bridge serve`
// run it (docs/stream-motion.md "Missions"): probe robots A and B (limits and
// live joints), plan with mission.hpp from those live positions, then stream
// both at once (one StreamClient thread each). A fault on either robot
// (alarm, watchdog, sequence anomaly, safety refusal) aborts the other with
// its slow-down ramp; nothing is retried. A dry run plans from the testbed's
// home positions and writes the joint streams to CSV without sending.
//
//   MissionRunner runner(testbed, opts);              // opts.robot_a/b = "udp://HOST:PORT"
//   MissionResult r = runner.run(policy, parse_target_pose("1.0950,0.1510,0.6384,0,0,0"));
//   if (!r.ok) std::cerr << r.stage << ": " << r.fault;
//
// Files written to out_dir (if set): robot_a_packets.csv / robot_b_packets.csv
// (every packet, stream_client.hpp), robot_a_joints.csv / robot_b_joints.csv
// (the planned stream: sample,t_s,j1_deg..j6_deg in the URDF convention),
// simulation.csv (the simulated EE/target path) and mission.json (the result).
#pragma once

#include "freefloat/bridge/mission.hpp"
#include "freefloat/bridge/stream_client.hpp"

#include <atomic>
#include <functional>
#include <mutex>
#include <string>

namespace freefloat::bridge {

struct MissionRunOptions {
  std::string robot_a;  // udp://HOST:PORT (not needed for a dry run)
  std::string robot_b;
  bool dry_run = false;
  std::string out_dir;  // "" = write nothing
  MissionOptions mission;
  StreamClientOptions client;  // name, log_csv and cycle_s are set per robot
  // Progress lines ("planning", "streaming robot A: 1200 samples"...); any thread.
  std::function<void(const std::string&)> progress;
  // Phase changes: "probing", "planning", "streaming", then the end state.
  std::function<void(const std::string&)> phase;
};

struct MissionResult {
  bool ok = false;
  std::string stage;  // where it ended: "probe", "plan", "stream", "done"
  std::string fault;  // empty when ok
  bool aborted = false;
  bool dry_run = false;
  // From the simulation.
  bool sim_success = false;
  double sim_final_distance_m = 0.0;  // d at the last step
  double sim_final_theta_deg = 0.0;   // ϑ at the last step
  double sim_min_distance_m = 0.0;
  std::size_t sim_steps = 0;
  // Robot B's target motion: "tumble" (the constant §7.4 drift and rates) or
  // "disturbance" (TumbleOptions::motion, with its samples and duration).
  std::string target_motion = "tumble";
  std::size_t target_motion_samples = 0;
  double target_motion_duration_s = 0.0;
  // Per robot.
  std::size_t samples_a = 0, samples_b = 0;
  double time_scale_a = 1.0, time_scale_b = 1.0;
  double min_separation_m = 0.0;  // closest the robots' elbow/wrist/flange points came (plan)
  StreamReport stream_a, stream_b;
  double plan_seconds = 0.0, stream_seconds = 0.0;
  std::string to_json() const;  // the fields above as one JSON object
};

class MissionRunner {
 public:
  // Loads nothing: the robot model comes from robot_model_path(testbed).
  // Throws std::invalid_argument (robot addresses missing without dry run, a
  // bad address) or common::ConfigError (robot model file).
  MissionRunner(TestbedConfig testbed, MissionRunOptions options);

  // Never throws for robot or planning failures: they come back in the
  // result (stage + fault). Throws only for I/O errors writing out_dir.
  MissionResult run(const policy::Policy& policy, const TargetEstimate& target);

  // Thread-safe: aborts a running mission (planning stops at the next
  // check; streaming slows to rest on both robots).
  void request_abort();

 private:
  struct Robots;  // the two clients and the models and joints planned from
  void say(const std::string& line) const;
  bool probe(MissionResult& res, Robots& robots);
  bool plan(MissionResult& res, const policy::Policy& policy, const TargetEstimate& target,
            const Robots& robots, MissionPlan& plan);
  void stream(MissionResult& res, const MissionPlan& plan, Robots& robots);
  MissionResult finish(MissionResult& res) const;

  TestbedConfig testbed_;
  MissionRunOptions options_;
  RobotModel model_;
  std::atomic<bool> abort_{false};
  std::mutex clients_mutex_;
  StreamClient* client_a_ = nullptr;
  StreamClient* client_b_ = nullptr;
};

}  // namespace freefloat::bridge
