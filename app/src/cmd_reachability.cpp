// `freefloat reachability`: for the episodes of a seeded evaluation suite,
// the best pose the arm can take for each target (kinematics, base fixed),
// i.e. the ceiling of any policy's success rate (docs/scenarios.md,
// "Reachability").
#include "commands.hpp"

#include "freefloat/envs/reachability.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/training/train_config.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::app {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

struct ReachabilityArgs {
  std::string scenario;
  std::string model;   // empty: the scenario's
  std::string config;  // a training config: its scenario with its scenario_overrides
  std::vector<std::string> overrides;
  int samples = 100;
  std::uint64_t seed = 0;
  int starts = 32;
  bool json = false;
};

constexpr const char* kBaseNote =
    "base held fixed at the origin with identity attitude: kinematic reachability; the "
    "free-floating base moves while the arm does";

envs::ScenarioConfig resolve(const ReachabilityArgs& args) {
  envs::ScenarioConfig scenario;
  if (!args.config.empty()) {
    scenario = training::load_train_config(args.config).scenario;
  } else if (!args.scenario.empty()) {
    scenario = envs::load_scenario(args.scenario);
  } else {
    throw std::invalid_argument("reachability needs --scenario NAME or --config FILE");
  }
  std::vector<std::string> all;
  if (!args.model.empty()) all.push_back("model=" + args.model);
  all.insert(all.end(), args.overrides.begin(), args.overrides.end());
  if (!all.empty()) {
    envs::apply_scenario_overrides(scenario, envs::overrides_from_assignments(all), "command line");
  }
  envs::validate_scenario(scenario, envs::scenario_model(scenario));
  return scenario;
}

nlohmann::json to_json(const envs::ReachabilityReport& r) {
  nlohmann::json j;
  j["scenario"] = r.scenario;
  j["model"] = r.model;
  j["seed"] = r.seed;
  j["samples"] = r.samples;
  j["random_starts"] = r.random_starts;
  j["base"] = "fixed";
  j["note"] = kBaseNote;
  j["d0_m"] = r.d0;
  j["theta0_deg"] = r.theta0 * kRadToDeg;
  j["success_needs_orientation"] = r.success_needs_orientation;
  j["reachable_fraction"] = r.reachable_fraction;
  j["median_best_theta_deg"] = r.median_best_theta * kRadToDeg;
  j["worst_best_theta_deg"] = r.worst_best_theta * kRadToDeg;
  j["median_best_d_m"] = r.median_best_d;
  j["worst_best_d_m"] = r.worst_best_d;
  nlohmann::json episodes = nlohmann::json::array();
  for (const auto& e : r.episodes) {
    nlohmann::json x;
    x["index"] = e.index;
    x["env_seed"] = e.env_seed;
    const auto& p = e.target.position;
    const auto& o = e.target.orientation;
    x["target"] = {{"position", {p.x(), p.y(), p.z()}},
                   {"orientation", {o.w(), o.x(), o.y(), o.z()}}};
    if (e.has_obstacle) x["obstacle"] = {e.obstacle.x(), e.obstacle.y(), e.obstacle.z()};
    x["d_m"] = e.d;
    x["theta_deg"] = e.theta * kRadToDeg;
    x["reachable"] = e.reachable;
    x["collision_free"] = e.collision_free;
    std::vector<double> q(e.q.data(), e.q.data() + e.q.size());
    x["q_rad"] = q;
    episodes.push_back(x);
  }
  j["episodes"] = episodes;
  return j;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string padded(const std::string& s, std::size_t width) {
  return s.size() >= width ? s : std::string(width - s.size(), ' ') + s;
}

void print_text(const envs::ReachabilityReport& r) {
  std::cout << "reachability of " << r.scenario << " on " << r.model << ": " << r.samples
            << " episodes (seed " << r.seed << "), home + " << r.random_starts
            << " random starts each\n"
            << "success: d < " << fixed(r.d0, 3) << " m"
            << (r.success_needs_orientation
                    ? " and theta < " + fixed(r.theta0 * kRadToDeg, 1) + " deg"
                    : std::string(" (position only)"))
            << "; " << kBaseNote << "\n\n";
  std::cout << padded("ep", 4) << padded("target x", 10) << padded("y", 8) << padded("z", 8)
            << padded("d [m]", 10) << padded("theta [deg]", 13) << "  reachable  q [deg]\n";
  for (const auto& e : r.episodes) {
    const auto& p = e.target.position;
    std::string q;
    for (Eigen::Index j = 0; j < e.q.size(); ++j) {
      if (j > 0) q += ' ';
      q += fixed(e.q[j] * kRadToDeg, 1);
    }
    std::string verdict = e.reachable ? "yes" : "no";
    if (!e.collision_free) verdict += " (collides)";
    std::cout << padded(std::to_string(e.index), 4) << padded(fixed(p.x(), 3), 10)
              << padded(fixed(p.y(), 3), 8) << padded(fixed(p.z(), 3), 8)
              << padded(fixed(e.d, 4), 10) << padded(fixed(e.theta * kRadToDeg, 2), 13) << "  "
              << verdict << std::string(verdict.size() < 9 ? 9 - verdict.size() : 1, ' ') << "  "
              << q << "\n";
  }
  std::cout << "\nreachable fraction: " << fixed(r.reachable_fraction, 3) << " ("
            << static_cast<int>(r.reachable_fraction * r.samples + 0.5) << " of " << r.samples
            << ")\n"
            << "best theta [deg]: median " << fixed(r.median_best_theta * kRadToDeg, 2)
            << ", worst " << fixed(r.worst_best_theta * kRadToDeg, 2) << "\n"
            << "best d [m]: median " << fixed(r.median_best_d, 4) << ", worst "
            << fixed(r.worst_best_d, 4) << "\n";
}

void run_reachability(const ReachabilityArgs& args) {
  const envs::ScenarioConfig scenario = resolve(args);
  envs::ReachabilityOptions options;
  options.samples = args.samples;
  options.seed = args.seed;
  options.random_starts = args.starts;
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last = start;
  options.progress = [&](int done, int total) {
    const auto now = Clock::now();
    if (now - last < std::chrono::seconds(3) && done != total) return;
    last = now;
    std::cerr << "reachability " << scenario.name << ": " << done << "/" << total << " episodes, "
              << fixed(std::chrono::duration<double>(now - start).count(), 1) << " s\n";
  };
  const envs::ReachabilityReport report = envs::reachability(scenario, options);
  if (args.json) {
    std::cout << to_json(report).dump() << "\n";
  } else {
    print_text(report);
  }
}

}  // namespace

void register_reachability_commands(CLI::App& app) {
  auto args = std::make_shared<ReachabilityArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reachability",
      "Best reachable pose for each episode of a seeded suite (base fixed, kinematics): the "
      "ceiling of any policy's success rate");
  cmd->add_option("--scenario", args->scenario, "Scenario name (spec §5) or file");
  cmd->add_option("--config", args->config,
                  "Training config (e.g. RUN_DIR/config.yaml): its scenario with its "
                  "scenario_overrides, as `freefloat evaluate --config`")
      ->check(CLI::ExistingFile)
      ->excludes("--scenario");
  cmd->add_option("--model", args->model,
                  "Model instead of the scenario's (e.g. ffsm6-roll-wrist); must have the "
                  "scenario's joint count");
  cmd->add_option("--set", args->overrides,
                  "Scenario override KEY=VALUE, e.g. reward.d0=0.1 (repeatable)");
  cmd->add_option("--samples", args->samples, "Episodes of the suite to examine")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Suite seed (episode i uses derive_seed(seed, i))")
      ->capture_default_str();
  cmd->add_option("--starts", args->starts, "Random starts per episode, besides home")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_flag("--json", args->json,
                "Print one JSON object: samples, reachable_fraction, median_best_theta_deg, "
                "worst_best_theta_deg, episodes [...]");
  cmd->callback([args] { run_reachability(*args); });
}

}  // namespace freefloat::app
