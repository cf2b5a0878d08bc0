// `freefloat robot-sim`: a simulated FANUC controller speaking Stream Motion
// on UDP (docs/stream-motion.md).
#include "bridge_cli.hpp"
#include "commands.hpp"

#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/robot_sim.hpp"

#include <chrono>
#include <iostream>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <thread>

namespace freefloat::app::bridge_cli {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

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
  install_stop_handlers();
  bridge::RobotSim sim(o);
  {
    std::lock_guard lock(*print_mutex);
    std::cout << "robot-sim: listening on " << sim.url() << " (" << o.model.name << ", cycle "
              << o.cycle_s * 1000 << " ms, protocol version " << o.version << ")" << std::endl;
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.seconds);
  while (!stop_flag().load() && (a.seconds <= 0 || std::chrono::steady_clock::now() < end)) {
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

}  // namespace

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

}  // namespace freefloat::app::bridge_cli
