// Pieces shared by the bridge's commands: `bridge` and `bridge serve`
// (cmd_bridge.cpp), the F/T sensor tools `bridge payload-id`, `bridge
// disturbance` and `bridge simulate-readings` (cmd_bridge_sensor.cpp), and
// `robot-sim` (cmd_robot_sim.cpp).
#pragma once

#include "freefloat/bridge/disturbance.hpp"
#include "freefloat/bridge/gravity.hpp"

#include <CLI/CLI.hpp>

#include <atomic>
#include <string>
#include <vector>

namespace freefloat::app::bridge_cli {

// Set by SIGINT/SIGTERM once install_stop_handlers() ran: the running loop
// stops at its next iteration (a POSIX handler can reach nothing else).
std::atomic<bool>& stop_flag();
void install_stop_handlers();

std::string default_model_path();  // the testbed robots' model file
// Throws std::invalid_argument naming the option when `path` is no file.
void require_file(const std::string& path, const std::string& option);
// "a,b,c,d,e,f": six finite numbers, or std::invalid_argument naming the option.
std::vector<double> parse_six(const std::string& text, const std::string& option);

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
                        bool required = true);
// The payload `bridge payload-id --json` wrote; std::invalid_argument names what is wrong.
bridge::Payload read_payload_json(const std::string& path);
// The target of --mass, --inertia, --position.
bridge::TargetBody target_body(const TargetArgs& a);

// `freefloat robot-sim` (cmd_robot_sim.cpp).
void add_robot_sim_command(CLI::App& app);
// `bridge payload-id`, `bridge disturbance`, `bridge simulate-readings` under
// `bridge` (cmd_bridge_sensor.cpp); returns them in that order.
std::vector<CLI::App*> add_sensor_commands(CLI::App& bridge);

}  // namespace freefloat::app::bridge_cli
