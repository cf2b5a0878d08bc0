#include "bridge_cli.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/number_list.hpp"

#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace freefloat::app::bridge_cli {

std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {
extern "C" void handle_bridge_signal(int) { stop_flag().store(true); }
}  // namespace

void install_stop_handlers() {
  stop_flag().store(false);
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

std::vector<double> parse_six(const std::string& text, const std::string& option) {
  std::string item;
  const std::optional<std::vector<double>> parsed = common::parse_number_list(text, &item);
  if (!parsed) {
    throw std::invalid_argument(option + " '" + text + "': '" + item +
                                "' is not a number (expected six comma-separated numbers)");
  }
  const std::vector<double>& v = *parsed;
  if (v.size() != 6) {
    throw std::invalid_argument(option + " '" + text + "': " + std::to_string(v.size()) +
                                " values, expected six comma-separated numbers");
  }
  return v;
}

void add_target_options(CLI::App* cmd, TargetArgs& a, const std::string& position_at,
                        bool required) {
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

}  // namespace freefloat::app::bridge_cli
