// The hardware bridge (spec §8, docs/stream-motion.md, docs/bridge.md):
// `bridge` (one capture mission streamed to robots A and B) and `bridge serve`
// (the testbed's long-running service). The F/T sensor tools are in
// cmd_bridge_sensor.cpp, `robot-sim` in cmd_robot_sim.cpp.
#include "bridge_cli.hpp"
#include "commands.hpp"

#include "freefloat/bridge/bridge_service.hpp"
#include "freefloat/bridge/disturbance.hpp"
#include "freefloat/bridge/mission_runner.hpp"
#include "freefloat/common/address.hpp"
#include "freefloat/common/log_stamp.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/transport/curve.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::app {
namespace {

using bridge_cli::install_stop_handlers;
using bridge_cli::require_file;
using bridge_cli::stop_flag;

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
  install_stop_handlers();
  bridge::MissionRunner runner(bridge::load_testbed_config(a.mission.testbed), o);
  // SIGINT/SIGTERM: slow both robots to rest along their paths, then stop.
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    while (!done.load()) {
      if (stop_flag().load()) {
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

struct ServeArgs {
  std::string listen = "tcp://127.0.0.1:5590";
  bool allow_remote = false;
  bool insecure = false;  // --allow-remote without CURVE, on purpose
  std::string curve_server_key, curve_authorized;
  std::string policy;
  std::string policy_dir;  // where load_policy may read ("" = --policy's directory)
  // Live F/T readings: the payload and the target (as `bridge disturbance`).
  bridge_cli::TargetArgs target;
  double delay = 0.0, readings_max_age = 1.0;
  std::string readings_udp;  // udp://HOST:PORT of a readings stream ("" = none)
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
    o.payload = bridge_cli::read_payload_json(a.target.payload);
    o.target_body = bridge_cli::target_body(a.target);
    o.disturbance.compensation_delay_s = a.delay;
    o.readings_max_age_s = a.readings_max_age;
    o.readings_udp = a.readings_udp;
  } else if (!a.readings_udp.empty()) {
    throw std::invalid_argument(
        "--readings-udp needs the payload and target the readings move (--payload, --mass, "
        "--inertia)");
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
  install_stop_handlers();
  const common::StampedLines stamped(std::cout);
  bridge::BridgeService svc(o);
  std::cout << "bridge serve: listening on " << svc.endpoint();
  if (o.curve) {
    std::cout << " (CURVE on, " << o.curve_authorized.size() << " client key(s) admitted)";
  }
  if (svc.metrics_port() != 0) {
    std::cout << ", metrics http://" << a.metrics_host << ":" << svc.metrics_port() << "/metrics";
  }
  if (svc.readings_port() != 0) std::cout << ", F/T readings on UDP port " << svc.readings_port();
  std::cout << (a.mission.dry_run ? " (dry run: nothing is sent to robots)" : "") << std::endl;
  std::cout << "bridge serve: policy " << policy_line(svc) << std::endl;
  svc.serve(stop_flag());
  std::cout << "bridge serve: stopped (state " << svc.state() << ")" << std::endl;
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
  bridge_cli::add_target_options(serve, serve_args->target, "at the first reading", false);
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
  serve->add_option(
      "--readings-udp", serve_args->readings_udp,
      "Take robot B's F/T readings as a UDP stream too: udp://HOST:PORT (0: any free port); "
      "each datagram one batch, a reading per line as t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,"
      "tx_nm,ty_nm,tz_nm (loopback unless --allow-remote)");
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

}  // namespace

void register_bridge_commands(CLI::App& app) {
  bridge_cli::add_robot_sim_command(app);
  auto bridge_args = std::make_shared<BridgeArgs>();
  CLI::App* br = app.add_subcommand(
      "bridge",
      "Run a capture mission (§7.6) on the HIL testbed: plan with the policy, stream robots A and "
      "B (docs/stream-motion.md)");
  br->add_option("--policy", bridge_args->policy, "Policy snapshot file");
  br->add_option("--target-pose", bridge_args->target_pose,
                 "Camera's target estimate x,y,z,roll,pitch,yaw (m, rad)");
  add_mission_options(br, bridge_args->mission);
  std::vector<CLI::App*> subcommands{add_serve_command(*br)};
  for (CLI::App* sensor_tool : bridge_cli::add_sensor_commands(*br))
    subcommands.push_back(sensor_tool);
  br->callback([bridge_args, subcommands] {
    for (const CLI::App* sub : subcommands) {
      if (sub->parsed()) return;
    }
    run_bridge(*bridge_args);
  });
}

}  // namespace freefloat::app
