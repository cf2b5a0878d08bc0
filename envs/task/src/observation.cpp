#include "freefloat/envs/observation.hpp"

#include <algorithm>
#include <stdexcept>

namespace freefloat::envs {

int ObservationLayout::index(const std::string& name) const {
  for (int i = 0; i < size(); ++i) {
    if (entries[static_cast<std::size_t>(i)].name == name) return i;
  }
  throw std::out_of_range("observation layout has no entry '" + name + "'");
}

std::vector<std::string> ObservationLayout::names() const {
  std::vector<std::string> out;
  out.reserve(entries.size());
  for (const auto& e : entries) out.push_back(e.name);
  return out;
}

ObservationLayout make_observation_layout(int joint_count, bool has_obstacle,
                                          const ObservationOptions& options) {
  ObservationLayout layout;
  auto add = [&](std::string name, std::string units, bool noisy) {
    layout.entries.push_back({std::move(name), std::move(units), noisy});
  };
  auto add3 = [&](const std::string& prefix, const std::string& units, bool noisy) {
    for (const char* axis : {"x", "y", "z"}) add(prefix + axis, units, noisy);
  };
  auto add_quat = [&](const std::string& prefix, bool noisy) {
    for (const char* c : {"qw", "qx", "qy", "qz"}) add(prefix + c, "1", noisy);
  };
  for (int i = 1; i <= joint_count; ++i)
    add(std::string("q").append(std::to_string(i)), "rad", false);
  for (int i = 1; i <= joint_count; ++i)
    add(std::string("dq").append(std::to_string(i)), "rad/s", false);
  add3("ee_", "m", false);
  add_quat("ee_", false);
  add3("ee_v", "m/s", false);
  add3("ee_w", "rad/s", false);
  add3("target_", "m", true);
  add_quat("target_", true);
  add3("target_v", "m/s", true);
  add3("target_w", "rad/s", true);
  if (has_obstacle) add3("obstacle_", "m", true);
  add3("rel_", "m", true);
  add("d", "m", true);
  add("theta", "rad", true);
  if (options.joint_sincos) {
    for (int i = 1; i <= joint_count; ++i)
      add(std::string("sin_q").append(std::to_string(i)), "1", false);
    for (int i = 1; i <= joint_count; ++i)
      add(std::string("cos_q").append(std::to_string(i)), "1", false);
  }
  if (options.orientation_error) add3("theta_v", "rad", true);
  return layout;
}

ObservationOptions observation_options_of(const std::vector<std::string>& names) {
  const auto has = [&](const char* name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  ObservationOptions options;
  options.joint_sincos = has("sin_q1");
  options.orientation_error = has("theta_vx");
  return options;
}

}  // namespace freefloat::envs
