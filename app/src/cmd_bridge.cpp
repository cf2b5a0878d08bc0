// The hardware bridge (spec §8, docs/stream-motion.md, docs/bridge.md):
// `robot-sim` (a simulated FANUC controller on UDP), `bridge` (one capture
// mission streamed to robots A and B) and `bridge serve` (the testbed's
// long-running service).
#include "commands.hpp"

#include "freefloat/common/log_stamp.hpp"

#include "freefloat/bridge/bridge_service.hpp"
#include "freefloat/bridge/disturbance.hpp"
#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/gravity.hpp"
#include "freefloat/bridge/mission_runner.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/robot_sim.hpp"
#include "freefloat/common/address.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/transport/curve.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::app {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// POSIX signal handlers can reach nothing else: the flag only asks the
// running loop to stop at its next iteration.
std::atomic<bool>& bridge_stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}
extern "C" void handle_bridge_signal(int) { bridge_stop_flag().store(true); }
void install_bridge_stop_handlers() {
  bridge_stop_flag().store(false);
  std::signal(SIGINT, handle_bridge_signal);
  std::signal(SIGTERM, handle_bridge_signal);
}

std::string default_model_path() { return "configs/testbed/m20id25.yaml"; }

void require_file(const std::string& path, const std::string& option) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::invalid_argument(option + " " + path +
                                ": no such file (run from the repository root or pass " + option +
                                " PATH)");
  }
}

// "a,b,c,d,e,f": six finite numbers.
std::vector<double> parse_six(const std::string& text, const std::string& option) {
  std::vector<double> v;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used == 0 || used != item.size() || !std::isfinite(x)) {
      throw std::invalid_argument(option + " '" + text + "': '" + item +
                                  "' is not a number (expected six comma-separated numbers)");
    }
    v.push_back(x);
  }
  if (v.size() != 6) {
    throw std::invalid_argument(option + " '" + text + "': " + std::to_string(v.size()) +
                                " values, expected six comma-separated numbers");
  }
  return v;
}

struct RobotSimArgs {
  std::string host = "127.0.0.1";
  int port = 60015;
  int cycle_ms = 8;
  int version = 1;
  std::string config;
  std::string model;
  std::string initial_deg;
  double servo_tau_s = -1;  // < 0: keep the config's / the default
  double seconds = 0;       // 0: until SIGINT/SIGTERM
};

void run_robot_sim(const RobotSimArgs& a, const CLI::App& cmd) {
  bridge::RobotSimOptions o;
  if (!a.config.empty()) {
    require_file(a.config, "--config");
    o = bridge::load_robot_sim_options(a.config);
  } else {
    const std::string model = a.model.empty() ? default_model_path() : a.model;
    require_file(model, "--model");
    o.model = bridge::load_robot_model(model);
  }
  if (!a.model.empty() && !a.config.empty()) o.model = bridge::load_robot_model(a.model);
  // Command-line flags given explicitly override the config file.
  if (a.config.empty() || cmd.count("--cycle-ms") > 0) o.cycle_s = a.cycle_ms / 1000.0;
  if (a.config.empty() || cmd.count("--version") > 0)
    o.version = static_cast<std::uint32_t>(a.version);
  if (!a.initial_deg.empty()) {
    const auto v = parse_six(a.initial_deg, "--initial-deg");
    for (int i = 0; i < 6; ++i) o.initial[i] = v[static_cast<std::size_t>(i)] * kDeg;
  }
  if (a.servo_tau_s >= 0) o.servo_tau_s = a.servo_tau_s;
  o.host = a.host;
  o.port = static_cast<std::uint16_t>(a.port);
  auto print_mutex = std::make_shared<std::mutex>();
  o.log = [print_mutex](const std::string& line) {
    std::lock_guard lock(*print_mutex);
    std::cout << "robot-sim: " << line << std::endl;
  };
  install_bridge_stop_handlers();
  bridge::RobotSim sim(o);
  {
    std::lock_guard lock(*print_mutex);
    std::cout << "robot-sim: listening on " << sim.url() << " (" << o.model.name << ", cycle "
              << o.cycle_s * 1000 << " ms, protocol version " << o.version << ")" << std::endl;
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.seconds);
  while (!bridge_stop_flag().load() && (a.seconds <= 0 || std::chrono::steady_clock::now() < end)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto alarms = sim.alarms();
  std::lock_guard lock(*print_mutex);
  std::cout << "robot-sim: stopped; " << sim.commands_accepted() << " commands accepted, "
            << sim.sessions_completed() << " streams completed, " << alarms.size() << " alarm(s)"
            << std::endl;
  for (const auto& al : alarms)
    std::cout << "robot-sim: alarm " << al.code << " " << al.message << "\n";
}

// Options shared by `bridge` and `bridge serve`.
struct MissionArgs {
  std::string testbed = "configs/testbed/testbed.yaml";
  std::string robot_a, robot_b;
  int mode = 1;
  bool dry_run = false;
  std::string out;
  int cycle_ms = 8;
  int protocol = 1;
  std::string scenario;  // "": the snapshot's scenario
  int max_steps = 0;
  int watchdog_ms = 100;
  std::uint64_t seed = 0;
  std::string target_motion;  // "": the constant §7.4 tumble
};

void add_mission_options(CLI::App* cmd, MissionArgs& a) {
  cmd->add_option("--testbed", a.testbed,
                  "Testbed layout (robot bases, tools; default configs/testbed/testbed.yaml)");
  cmd->add_option("--robot-a", a.robot_a, "Robot A's controller, udp://HOST:PORT (port 60015)");
  cmd->add_option("--robot-b", a.robot_b, "Robot B's controller, udp://HOST:PORT");
  cmd->add_option("--mode", a.mode, "Kinematic equivalence mode (spec §8): 1 or 2")
      ->check(CLI::IsMember({1, 2}));
  cmd->add_flag("--dry-run", a.dry_run, "Plan and write the joint streams to CSV; send nothing");
  cmd->add_option("--out", a.out, "Directory for packet logs, joint streams and mission.json");
  cmd->add_option("--cycle-ms", a.cycle_ms, "Controller cycle: 8 (default) or 4 ms")
      ->check(CLI::IsMember({8, 4}));
  cmd->add_option("--protocol", a.protocol, "Stream Motion protocol version 1..3")
      ->check(CLI::Range(1, 3));
  cmd->add_option("--scenario", a.scenario,
                  "Scenario the policy runs in (default: the one in the snapshot)");
  cmd->add_option("--max-steps", a.max_steps, "Simulated control steps (0: the episode length)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--watchdog-ms", a.watchdog_ms,
                  "Stop streaming if a robot's status is missing this long (default 100)")
      ->check(CLI::Range(10, 5000));
  cmd->add_option("--seed", a.seed, "Environment reset seed");
  cmd->add_option("--target-motion", a.target_motion,
                  "MOTION.csv of `bridge disturbance` (the target's motion from F/T readings): "
                  "robot B plays it instead of the constant drift and tumble");
}

bridge::MissionRunOptions run_options(const MissionArgs& a, const std::string& snapshot_scenario) {
  bridge::MissionRunOptions o;
  o.robot_a = a.robot_a;
  o.robot_b = a.robot_b;
  o.dry_run = a.dry_run;
  o.out_dir = a.out;
  o.mission.mode =
      a.mode == 1 ? bridge::EquivalenceMode::kInertial : bridge::EquivalenceMode::kBaseRelative;
  // A snapshot names the scenario it was trained on; random (untrained)
  // snapshots carry the placeholder "none", which falls back to "reach".
  const bool named = !snapshot_scenario.empty() && snapshot_scenario != "none";
  o.mission.scenario = !a.scenario.empty() ? a.scenario
                       : named             ? snapshot_scenario
                                           : o.mission.scenario;
  o.mission.max_steps = a.max_steps;
  o.mission.seed = a.seed;
  if (!a.target_motion.empty()) {
    require_file(a.target_motion, "--target-motion");
    o.mission.tumble.motion = bridge::read_motion_csv(a.target_motion);
  }
  o.mission.shaping.cycle_s = a.cycle_ms / 1000.0;
  o.client.version = static_cast<std::uint32_t>(a.protocol);
  o.client.status_timeout = std::chrono::milliseconds(a.watchdog_ms);
  return o;
}

struct BridgeArgs {
  std::string policy;
  std::string target_pose;
  MissionArgs mission;
};

void run_bridge(const BridgeArgs& a) {
  if (a.policy.empty()) throw std::invalid_argument("bridge: --policy FILE is required");
  if (a.target_pose.empty()) {
    throw std::invalid_argument(
        "bridge: --target-pose x,y,z,roll,pitch,yaw is required (m, rad), e.g. "
        "1.0950,0.1510,0.6384,0,0,0");
  }
  const bridge::TargetEstimate target = bridge::parse_target_pose(a.target_pose);
  require_file(a.mission.testbed, "--testbed");
  const policy::PolicySnapshot snap = policy::load_snapshot(a.policy);
  const policy::Policy pol(snap);
  bridge::MissionRunOptions o = run_options(a.mission, snap.metadata.scenario_name);
  o.mission.observation = envs::observation_options_of(snap.metadata.observation_names);
  o.progress = [](const std::string& line) { std::cout << "bridge: " << line << std::endl; };
  install_bridge_stop_handlers();
  bridge::MissionRunner runner(bridge::load_testbed_config(a.mission.testbed), o);
  // SIGINT/SIGTERM: slow both robots to rest along their paths, then stop.
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    while (!done.load()) {
      if (bridge_stop_flag().load()) {
        runner.request_abort();
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  bridge::MissionResult r;
  try {
    r = runner.run(pol, target);
  } catch (...) {
    done.store(true);
    watcher.join();
    throw;
  }
  done.store(true);
  watcher.join();
  if (!a.mission.out.empty()) std::cout << "bridge: wrote " << a.mission.out << "/mission.json\n";
  if (!r.ok) throw std::runtime_error("mission stopped at " + r.stage + ": " + r.fault);
  std::cout << "bridge: " << (r.dry_run ? "dry run complete" : "mission complete") << std::endl;
}

// The payload on robot B's sensor and the target it carries (`bridge
// disturbance`, `bridge simulate-readings`, and `bridge serve`'s live readings,
// where they are optional).
struct TargetArgs {
  std::string payload;  // JSON of `bridge payload-id --json`
  double mass = 0.0;
  std::vector<double> inertia;   // Ixx,Iyy,Izz[,Ixy,Ixz,Iyz], kg·m²
  std::vector<double> position;  // x,y,z, m
};

void add_target_options(CLI::App* cmd, TargetArgs& a, const std::string& position_at,
                        bool required = true) {
  cmd->add_option("--payload", a.payload, "JSON of `bridge payload-id --json`")
      ->required(required)
      ->check(CLI::ExistingFile);
  cmd->add_option("--mass", a.mass, "The target's mass, kg")
      ->required(required)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--inertia", a.inertia,
                  "The target's inertia about its CoG in the sensor axes, kg·m²: "
                  "Ixx,Iyy,Izz[,Ixy,Ixz,Iyz]")
      ->required(required)
      ->delimiter(',');
  cmd->add_option("--position", a.position,
                  "The target's CoG " + position_at + ", x,y,z in m (lab; default 0,0,0)")
      ->delimiter(',');
}

bridge::Payload read_payload_json(const std::string& path);
bridge::TargetBody target_body(const TargetArgs& a);

struct ServeArgs {
  std::string listen = "tcp://127.0.0.1:5590";
  bool allow_remote = false;
  bool insecure = false;  // --allow-remote without CURVE, on purpose
  std::string curve_server_key, curve_authorized;
  std::string policy;
  std::string policy_dir;  // where load_policy may read ("" = --policy's directory)
  // Live F/T readings: the payload and the target (as `bridge disturbance`).
  TargetArgs target;
  double delay = 0.0, readings_max_age = 1.0;
  std::string operator_key;  // CURVE keys that may clear a fault remotely (file or dir)
  std::string learner;
  // A CURVE learner: this bridge's .secret and the learner's .public, the
  // pair `freefloat status/pull` take as --curve-client-key/--curve-server-key
  // (renamed here: --curve-server-key is this service's own key).
  std::string learner_client_key, learner_server_key;
  int learner_timeout_ms = 1000;
  int metrics_port = -1;
  std::string metrics_host = "127.0.0.1";
  MissionArgs mission;
};

// "FILE (version N from ENDPOINT)" or "none", from the service's status.
std::string policy_line(bridge::BridgeService& svc) {
  const auto st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
  if (!st.contains("policy") || st["policy"].is_null()) return "none (load_policy or pull_policy)";
  return st["policy"].get<std::string>() + ", policy_version " +
         std::to_string(st.value("policy_version", std::uint64_t{0}));
}

// Both or neither; read with the same checks as every CURVE client's keys
// (transport/curve.hpp: a secret readable by others, or a file that is not
// one Z85 key, is refused naming the file).
std::optional<transport::CurveClientKeys> learner_curve_keys(const ServeArgs& a) {
  auto keys =
      transport::read_client_keys(a.learner_client_key, a.learner_server_key,
                                  "--learner-curve-client-key", "--learner-curve-server-key");
  if (keys && a.learner.empty()) {
    throw std::invalid_argument(
        "--learner-curve-client-key and --learner-curve-server-key need --learner ENDPOINT (the "
        "learner's request address)");
  }
  return keys;
}

void run_serve(const ServeArgs& a) {
  if (a.policy.empty() && a.learner.empty()) {
    throw std::invalid_argument(
        "bridge serve: give --policy FILE (a snapshot) or --learner ENDPOINT (pull the newest)");
  }
  require_file(a.mission.testbed, "--testbed");
  bridge::BridgeServiceOptions o;
  o.listen = a.listen;
  o.allow_remote = a.allow_remote;
  if (a.curve_server_key.empty() != a.curve_authorized.empty()) {
    throw std::invalid_argument(
        "CURVE on bridge serve needs both --curve-server-key (its .secret file) and "
        "--curve-authorized (allow-list file or directory of client .public files)");
  }
  if (!a.curve_server_key.empty()) {
    o.curve = transport::read_keypair(a.curve_server_key);
    o.curve_authorized = transport::read_authorized_keys(a.curve_authorized);
  }
  common::require_curve_for_remote("bridge serve", a.allow_remote, o.curve.has_value(), a.insecure);
  o.policy_path = a.policy;
  o.policy_dir = a.policy_dir;
  if (!a.target.payload.empty()) {
    if (!(a.target.mass > 0) || a.target.inertia.empty()) {
      throw std::invalid_argument(
          "--payload (live F/T readings) needs the target's --mass and --inertia too");
    }
    o.payload = read_payload_json(a.target.payload);
    o.target_body = target_body(a.target);
    o.disturbance.compensation_delay_s = a.delay;
    o.readings_max_age_s = a.readings_max_age;
  }
  if (!a.operator_key.empty()) {
    if (!o.curve) {
      throw std::invalid_argument(
          "--operator-key needs CURVE on the bridge's socket (--curve-server-key and "
          "--curve-authorized): the key is how an operator's client is recognised");
    }
    o.operator_keys = transport::read_authorized_keys(a.operator_key);
  }
  o.learner = a.learner;
  o.learner_curve = learner_curve_keys(a);
  o.learner_timeout = std::chrono::milliseconds(a.learner_timeout_ms);
  o.testbed_path = a.mission.testbed;
  o.metrics_port = a.metrics_port;
  o.metrics_host = a.metrics_host;
  std::string scenario;
  if (!a.policy.empty() && std::filesystem::exists(a.policy)) {
    scenario = policy::load_snapshot(a.policy).metadata.scenario_name;
  }
  o.run = run_options(a.mission, scenario);
  o.run.progress = [](const std::string& line) {
    std::cout << "bridge serve: " << line << std::endl;
  };
  install_bridge_stop_handlers();
  const common::StampedLines stamped(std::cout);
  bridge::BridgeService svc(o);
  std::cout << "bridge serve: listening on " << svc.endpoint();
  if (o.curve) {
    std::cout << " (CURVE on, " << o.curve_authorized.size() << " client key(s) admitted)";
  }
  if (svc.metrics_port() != 0) {
    std::cout << ", metrics http://" << a.metrics_host << ":" << svc.metrics_port() << "/metrics";
  }
  std::cout << (a.mission.dry_run ? " (dry run: nothing is sent to robots)" : "") << std::endl;
  std::cout << "bridge serve: policy " << policy_line(svc) << std::endl;
  svc.serve(bridge_stop_flag());
  std::cout << "bridge serve: stopped (state " << svc.state() << ")" << std::endl;
}

struct PayloadIdArgs {
  std::string readings;
  bool tared = false;
  bool json = false;
};

// The payload on robot B's wrist sensor from static readings in several
// poses (gravity.hpp); refusals (too few or too similar poses, bad file)
// are the reader's and identify_payload's messages.
void run_payload_id(const PayloadIdArgs& a) {
  const std::vector<bridge::GravityReading> readings = bridge::read_ft_readings_csv(a.readings);
  bridge::IdentifyOptions options;
  options.estimate_bias = !a.tared;
  const bridge::PayloadFit fit = bridge::identify_payload(readings, options);
  const bridge::Payload& p = fit.payload;
  const auto v = [](const Eigen::Vector3d& x) { return std::vector<double>{x[0], x[1], x[2]}; };
  if (a.json) {
    std::cout << nlohmann::json{{"readings_file", a.readings},
                                {"readings", fit.readings},
                                {"tared", a.tared},
                                {"mass_kg", p.mass},
                                {"cog_m", v(p.cog)},
                                {"bias_force_n", v(p.bias_force)},
                                {"bias_moment_nm", v(p.bias_moment)},
                                {"rms_force_residual_n", fit.rms_force_residual},
                                {"rms_moment_residual_nm", fit.rms_moment_residual}}
                     .dump()
              << std::endl;
    return;
  }
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(3);
  os << "payload:   " << p.mass << " kg, centre of gravity (" << 1e3 * p.cog[0] << ", "
     << 1e3 * p.cog[1] << ", " << 1e3 * p.cog[2] << ") mm in the sensor frame\n";
  if (a.tared) {
    os << "bias:      none (--tared: readings taken after zeroing the sensor)\n";
  } else {
    os << "bias:      force (" << p.bias_force[0] << ", " << p.bias_force[1] << ", "
       << p.bias_force[2] << ") N, moment (" << p.bias_moment[0] << ", " << p.bias_moment[1] << ", "
       << p.bias_moment[2] << ") N·m\n";
  }
  os.precision(4);
  os << "residual:  rms " << fit.rms_force_residual << " N, " << fit.rms_moment_residual
     << " N·m over " << fit.readings << " readings (" << a.readings << ")\n";
  std::cout << os.str() << std::flush;
}

struct DisturbanceArgs {
  std::string readings, out;
  TargetArgs target;
  double delay = 0.0;
  double deadband_force = 0.0, deadband_moment = 0.0;
};

// The payload `bridge payload-id --json` wrote.
bridge::Payload read_payload_json(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(common::read_file(path));
  } catch (const std::exception& e) {
    throw std::invalid_argument("--payload " + path +
                                ": not a JSON file of `bridge payload-id "
                                "--json` (" +
                                e.what() + ")");
  }
  const auto vec = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3)
      throw std::invalid_argument("--payload " + path + ": no \"" + std::string(key) +
                                  "\" of three numbers (is it `bridge payload-id --json` output?)");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      if (!j[key][i].is_number())
        throw std::invalid_argument("--payload " + path + ": \"" + key + "\" holds a non-number");
      v[i] = j[key][i].get<double>();
    }
    return v;
  };
  if (!j.contains("mass_kg") || !j["mass_kg"].is_number() || !(j["mass_kg"].get<double>() > 0))
    throw std::invalid_argument("--payload " + path + ": no positive \"mass_kg\"");
  bridge::Payload p;
  p.mass = j["mass_kg"].get<double>();
  p.cog = vec("cog_m");
  p.bias_force = vec("bias_force_n");
  p.bias_moment = vec("bias_moment_nm");
  return p;
}

// The target of --mass, --inertia, --position.
bridge::TargetBody target_body(const TargetArgs& a) {
  const std::vector<double>& I = a.inertia;
  const std::vector<double>& position = a.position;
  bridge::TargetBody body;
  body.mass = a.mass;
  if (I.size() != 3 && I.size() != 6)
    throw std::invalid_argument("--inertia: give Ixx,Iyy,Izz or Ixx,Iyy,Izz,Ixy,Ixz,Iyz (kg·m²)");
  body.inertia << I[0], 0, 0, 0, I[1], 0, 0, 0, I[2];
  if (I.size() == 6) {
    body.inertia(0, 1) = body.inertia(1, 0) = I[3];
    body.inertia(0, 2) = body.inertia(2, 0) = I[4];
    body.inertia(1, 2) = body.inertia(2, 1) = I[5];
  }
  if (!position.empty()) {
    if (position.size() != 3) throw std::invalid_argument("--position: give x,y,z (m)");
    body.position = Eigen::Vector3d(position[0], position[1], position[2]);
  }
  return body;
}

// The target's motion from a stream of F/T readings (disturbance.hpp).
void run_disturbance(const DisturbanceArgs& a) {
  const std::vector<bridge::TimedReading> readings = bridge::read_timed_ft_readings_csv(a.readings);
  const bridge::Payload payload = read_payload_json(a.target.payload);
  const bridge::TargetBody body = target_body(a.target);
  const std::vector<bridge::MotionSample> motion =
      bridge::target_motion(readings, payload, body,
                            {.compensation_delay_s = a.delay,
                             .force_deadband_n = a.deadband_force,
                             .moment_deadband_nm = a.deadband_moment});
  common::write_file_atomically(a.out, bridge::motion_csv(motion));
  const bridge::MotionSample& last = motion.back();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(4);
  os << "motion:    " << motion.size() << " samples over " << last.t - motion.front().t << " s ("
     << readings.size() << " readings, compensation delay " << a.delay << " s) -> " << a.out << "\n"
     << "final:     moved " << (last.position - body.position).norm() << " m, speed "
     << last.velocity.norm() << " m/s, turning "
     << last.angular_velocity.norm() * 180.0 / std::numbers::pi << " deg/s\n";
  std::cout << os.str() << std::flush;
}

struct SimulateReadingsArgs {
  std::string out, motion_out;
  TargetArgs target;
  std::vector<std::string> pushes;  // START,END,FX,FY,FZ[,MX,MY,MZ]
  double duration = 0.0, rate = 250.0;
};

bridge::ScriptedPush parse_push(const std::string& text) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string field; std::getline(in, field, ',');) {
    std::size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(field, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != field.size() || !std::isfinite(x)) {
      v.clear();
      break;
    }
    v.push_back(x);
  }
  if (v.size() != 5 && v.size() != 8) {
    throw std::invalid_argument("--push '" + text +
                                "': give START,END,FX,FY,FZ[,MX,MY,MZ] (s, N in the lab frame, "
                                "N·m in the target's axes), finite numbers");
  }
  bridge::ScriptedPush p{.start_s = v[0], .end_s = v[1], .force_lab = {v[2], v[3], v[4]}};
  if (v.size() == 8) p.moment_body = Eigen::Vector3d(v[5], v[6], v[7]);
  return p;
}

// Readings robot B's sensor would give while scripted pushes move the
// target: the sensor loop run without hardware (disturbance.hpp).
void run_simulate_readings(const SimulateReadingsArgs& a) {
  const bridge::Payload payload = read_payload_json(a.target.payload);
  const bridge::TargetBody body = target_body(a.target);
  std::vector<bridge::ScriptedPush> pushes;
  for (const std::string& p : a.pushes) pushes.push_back(parse_push(p));
  const std::vector<bridge::MotionSample> truth = bridge::scripted_motion(body, pushes, a.duration);
  const std::vector<bridge::TimedReading> readings = bridge::readings_of(truth, payload, a.rate);
  common::write_file_atomically(a.out, bridge::readings_csv(readings));
  if (!a.motion_out.empty()) {
    std::vector<bridge::MotionSample> every_4ms;  // the motion file's usual spacing
    for (std::size_t i = 0; i < truth.size(); i += 4) every_4ms.push_back(truth[i]);
    if ((truth.size() - 1) % 4 != 0) every_4ms.push_back(truth.back());
    common::write_file_atomically(a.motion_out, bridge::motion_csv(every_4ms));
  }
  const bridge::MotionSample& last = truth.back();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(4);
  os << "readings:  " << readings.size() << " over " << a.duration << " s at " << a.rate << " Hz ("
     << pushes.size() << " pushes) -> " << a.out << "\n"
     << "scripted:  moved " << (last.position - body.position).norm() << " m, speed "
     << last.velocity.norm() << " m/s, turning "
     << last.angular_velocity.norm() * 180.0 / std::numbers::pi << " deg/s"
     << (a.motion_out.empty() ? "" : " -> " + a.motion_out) << "\n";
  std::cout << os.str() << std::flush;
}

// `freefloat robot-sim`: a simulated controller.
void add_robot_sim_command(CLI::App& app) {
  auto sim_args = std::make_shared<RobotSimArgs>();
  CLI::App* sim = app.add_subcommand("robot-sim",
                                     "A simulated FANUC controller speaking Stream Motion on UDP "
                                     "(docs/stream-motion.md)");
  sim->add_option("--host", sim_args->host, "Address to bind (default 127.0.0.1)");
  sim->add_option("--port", sim_args->port, "UDP port (the robot's is 60015; 0: any free port)")
      ->check(CLI::Range(0, 65535));
  sim->add_option("--cycle-ms", sim_args->cycle_ms, "Controller cycle: 8 (default) or 4 ms")
      ->check(CLI::IsMember({8, 4}));
  sim->add_option("--version", sim_args->version, "Stream Motion protocol version 1..3")
      ->check(CLI::Range(1, 3));
  sim->add_option("--config", sim_args->config,
                  "Simulator config (YAML: robot_model, cycle_ms, version, initial_deg, "
                  "servo_tau_s, jump_factor, missed_cycles, limit_scale)");
  sim->add_option("--model", sim_args->model,
                  "Robot model file with the limits (default configs/testbed/m20id25.yaml)");
  sim->add_option(
      "--initial-deg", sim_args->initial_deg,
      "Power-on joint position J1..J6 in degrees (URDF convention), e.g. 0,0,0,0,-90,0");
  sim->add_option("--servo-tau", sim_args->servo_tau_s, "Servo lag time constant in s (0: none)");
  sim->add_option("--seconds", sim_args->seconds, "Stop after this many seconds (0: on SIGINT)");
  sim->callback([sim_args, sim] { run_robot_sim(*sim_args, *sim); });
}

// `freefloat bridge serve`: the testbed's long-running service.
CLI::App* add_serve_command(CLI::App& bridge) {
  auto serve_args = std::make_shared<ServeArgs>();
  CLI::App* serve = bridge.add_subcommand(
      "serve",
      "The testbed's long-running service: ZeroMQ REP, JSON requests (docs/stream-motion.md)");
  serve->add_option("--listen", serve_args->listen,
                    "REP bind address (default tcp://127.0.0.1:5590; port * = any)");
  serve->add_flag("--allow-remote", serve_args->allow_remote,
                  "Permit a non-loopback --listen and --metrics-host address (camera "
                  "pipeline, Prometheus on another host; needs the CURVE keys, or --insecure)");
  serve->add_flag("--insecure", serve_args->insecure,
                  "With --allow-remote and no CURVE keys: serve open anyway (any peer that "
                  "reaches the port can send missions, reset faults and load policies)");
  serve
      ->add_option("--curve-server-key", serve_args->curve_server_key,
                   "CURVE: this service's secret key file (freefloat keygen; mode 0600)")
      ->check(CLI::ExistingFile);
  serve
      ->add_option("--curve-authorized", serve_args->curve_authorized,
                   "CURVE: admitted client keys, an allow-list file or a directory of *.public")
      ->check(CLI::ExistingPath);
  serve->add_option("--policy", serve_args->policy, "Policy snapshot file");
  serve
      ->add_option("--policy-dir", serve_args->policy_dir,
                   "The only directory load_policy requests may read snapshots from (default: "
                   "--policy's directory; neither: load_policy is refused)")
      ->check(CLI::ExistingDirectory);
  serve
      ->add_option("--operator-key", serve_args->operator_key,
                   "CURVE: operators' client public keys (file or directory, as "
                   "--curve-authorized) that may clear a fault from another machine; without "
                   "one a fault is reset only from this machine")
      ->check(CLI::ExistingPath);
  // Live F/T readings (op readings): all three, or none.
  add_target_options(serve, serve_args->target, "at the first reading", false);
  serve
      ->add_option("--delay", serve_args->delay,
                   "Gravity compensation delay t_gc, s (thesis §7.3; default 0)")
      ->check(CLI::NonNegativeNumber);
  serve
      ->add_option("--readings-max-age", serve_args->readings_max_age,
                   "A mission with target_motion readings is refused when the newest readings "
                   "came longer ago than this, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  serve->add_option("--learner", serve_args->learner,
                    "Learner request endpoint to pull the newest snapshot from (tcp://HOST:PORT)");
  serve
      ->add_option("--learner-curve-client-key", serve_args->learner_client_key,
                   "CURVE learner: this bridge's secret key file (freefloat keygen; mode 0600; "
                   "its public key on the learner's --curve-authorized list)")
      ->check(CLI::ExistingFile);
  serve
      ->add_option("--learner-curve-server-key", serve_args->learner_server_key,
                   "CURVE learner: the learner's public key file (NAME.public)")
      ->check(CLI::ExistingFile);
  serve
      ->add_option("--learner-timeout-ms", serve_args->learner_timeout_ms,
                   "Give up on a silent learner after 3 attempts of this long (default 1000)")
      ->check(CLI::Range(10, 60000));
  serve
      ->add_option("--metrics-port", serve_args->metrics_port,
                   "Prometheus /metrics port (0: any free; default: none)")
      ->check(CLI::Range(0, 65535));
  serve->add_option("--metrics-host", serve_args->metrics_host, "Metrics bind address");
  add_mission_options(serve, serve_args->mission);
  serve->callback([serve_args] { run_serve(*serve_args); });
  return serve;
}

// `freefloat bridge payload-id`.
CLI::App* add_payload_id_command(CLI::App& bridge) {
  auto payload_args = std::make_shared<PayloadIdArgs>();
  CLI::App* payload = bridge.add_subcommand(
      "payload-id",
      "Identify the payload on robot B's F/T sensor (mass, centre of gravity, sensor bias) from "
      "static readings in several poses (thesis §7.3; docs/bridge.md \"F/T readings\")");
  payload
      ->add_option("--readings", payload_args->readings,
                   "CSV: w_deg,p_deg,r_deg (sensor orientation, FANUC W/P/R), fx_n,fy_n,fz_n, "
                   "tx_nm,ty_nm,tz_nm, optional t_s; one static pose per line")
      ->required()
      ->check(CLI::ExistingFile);
  payload->add_flag("--tared", payload_args->tared,
                    "The readings were taken after zeroing the sensor: fit no bias");
  payload->add_flag("--json", payload_args->json, "One JSON object instead of text");
  payload->callback([payload_args] { run_payload_id(*payload_args); });
  return payload;
}

// `freefloat bridge disturbance`.
CLI::App* add_disturbance_command(CLI::App& bridge) {
  auto dist_args = std::make_shared<DisturbanceArgs>();
  CLI::App* dist = bridge.add_subcommand(
      "disturbance",
      "The tumbling target's motion from a stream of F/T readings: gravity-compensated with the "
      "identified payload, applied to the target as a free rigid body after the compensation "
      "delay (thesis §7.3; docs/bridge.md \"The disturbance model\")");
  dist->add_option("--readings", dist_args->readings,
                   "CSV as for payload-id, with t_s (s, increasing): one reading per line")
      ->required()
      ->check(CLI::ExistingFile);
  add_target_options(dist, dist_args->target, "at the first reading");
  dist->add_option("--delay", dist_args->delay,
                   "Gravity compensation delay t_gc, s: a reading acts that long after it was "
                   "taken")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--force-deadband", dist_args->deadband_force,
                   "Contact forces below this are noise, N (default 0)")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--moment-deadband", dist_args->deadband_moment,
                   "Contact moments below this are noise, N·m (default 0)")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--out", dist_args->out, "MOTION.csv to write")->required();
  dist->callback([dist_args] { run_disturbance(*dist_args); });
  return dist;
}

// `freefloat bridge simulate-readings`.
CLI::App* add_simulate_readings_command(CLI::App& bridge) {
  auto sim_readings = std::make_shared<SimulateReadingsArgs>();
  CLI::App* simr = bridge.add_subcommand(
      "simulate-readings",
      "Readings robot B's F/T sensor would give while scripted pushes move the target (payload "
      "weight and bias included), to run the sensor loop without hardware (docs/bridge.md)");
  add_target_options(simr, sim_readings->target, "at t = 0");
  simr->add_option("--push", sim_readings->pushes,
                   "START,END,FX,FY,FZ[,MX,MY,MZ]: a push from START to END s, force in N "
                   "(lab) through the CoG, moment in N·m (target axes); repeatable")
      ->required();
  simr->add_option("--duration", sim_readings->duration, "Seconds of readings from t = 0")
      ->required()
      ->check(CLI::PositiveNumber);
  simr->add_option("--rate", sim_readings->rate, "Readings per second (default 250)")
      ->check(CLI::Range(0.001, 10000.0));
  simr->add_option("--out", sim_readings->out, "READINGS.csv to write")->required();
  simr->add_option("--motion-out", sim_readings->motion_out,
                   "Also write the scripted (true) motion as MOTION.csv");
  simr->callback([sim_readings] { run_simulate_readings(*sim_readings); });
  return simr;
}

}  // namespace

void register_bridge_commands(CLI::App& app) {
  add_robot_sim_command(app);
  auto bridge_args = std::make_shared<BridgeArgs>();
  CLI::App* br = app.add_subcommand(
      "bridge",
      "Run a capture mission (§7.6) on the HIL testbed: plan with the policy, stream robots A and "
      "B (docs/stream-motion.md)");
  br->add_option("--policy", bridge_args->policy, "Policy snapshot file");
  br->add_option("--target-pose", bridge_args->target_pose,
                 "Camera's target estimate x,y,z,roll,pitch,yaw (m, rad)");
  add_mission_options(br, bridge_args->mission);
  CLI::App* serve = add_serve_command(*br);
  CLI::App* payload = add_payload_id_command(*br);
  CLI::App* dist = add_disturbance_command(*br);
  CLI::App* simr = add_simulate_readings_command(*br);
  br->callback([bridge_args, serve, payload, dist, simr] {
    if (serve->parsed() || payload->parsed() || dist->parsed() || simr->parsed()) return;
    run_bridge(*bridge_args);
  });
}

}  // namespace freefloat::app
