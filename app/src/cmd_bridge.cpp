// The hardware bridge (issue 6, spec §8, docs/stream-motion.md, docs/bridge.md):
// `robot-sim` (a simulated FANUC controller on UDP), `bridge` (one capture
// mission streamed to robots A and B) and `bridge serve` (the testbed's
// long-running service).
#include "commands.hpp"

#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/robot_sim.hpp"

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

}  // namespace

void register_bridge_commands(CLI::App& app) {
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

}  // namespace freefloat::app
