#include "freefloat/evaluator/trace.hpp"

#include "episode.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/units.hpp"
#include "freefloat/envs/env.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>

namespace freefloat::evaluator {

namespace {

nlohmann::json vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json quat(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

// Per-joint series: one array per joint, from the row-major samples.
nlohmann::json per_joint(const std::vector<double>& rows, int samples, int joints) {
  nlohmann::json out = nlohmann::json::array();
  for (int j = 0; j < joints; ++j) {
    nlohmann::json series = nlohmann::json::array();
    for (int k = 0; k < samples; ++k) {
      series.push_back(rows[static_cast<std::size_t>(k) * static_cast<std::size_t>(joints) +
                            static_cast<std::size_t>(j)]);
    }
    out.push_back(std::move(series));
  }
  return out;
}

}  // namespace

EpisodeTrace trace_episode(const policy::Policy& policy, const envs::ScenarioConfig& scenario,
                           const SuiteOptions& suite, int index) {
  if (index < 0 || index >= suite.episodes) {
    throw std::invalid_argument("trace episode index " + std::to_string(index) +
                                " is outside the suite (0 .. " +
                                std::to_string(suite.episodes - 1) + ")");
  }
  // Evaluation suites start from the spec §5 initial conditions, whatever the actors train on.
  envs::Env env(envs::evaluation_scenario(scenario));
  detail::check_fits(policy, env, scenario);
  auto workspace = policy.make_workspace(1);
  Eigen::VectorXf obs(env.observation_size());
  Eigen::VectorXf action(env.action_size());
  EpisodeTrace trace;
  trace.episode_index = index;
  const std::uint64_t seed = common::derive_seed(suite.seed, static_cast<std::uint64_t>(index));
  detail::run_episode(policy, workspace, env, seed, obs, action, &trace);
  return trace;
}

std::string to_json(const EpisodeTrace& t) {
  const int n = t.samples();
  nlohmann::json j;
  j["scenario"] = t.scenario;
  j["model"] = t.model;
  j["episode_index"] = t.episode_index;
  j["control_dt"] = t.control_dt;
  j["joints"] = t.joints;
  j["links"] = t.links;
  j["result"] = detail::episode_json(t.result);
  j["target"] = {{"position", vec3(t.target.position)},
                 {"orientation", quat(t.target.orientation)}};
  j["has_obstacle"] = t.has_obstacle;
  if (t.has_obstacle) j["obstacle"] = vec3(t.obstacle);
  j["obstacle_radius"] = t.obstacle_radius;
  j["cone"] = {{"height", t.cone.height},
               {"radius", t.cone.radius},
               {"axis", vec3(t.cone.axis)},
               {"penalised", t.cone_penalised}};
  j["d0"] = t.d0;
  j["theta0_deg"] = t.theta0 * common::kDegPerRad;
  j["success_needs_orientation"] = t.success_needs_orientation;
  j["base_size"] = t.base_size;
  j["link_radius"] = t.link_radius;
  j["torque_limit"] = t.torque_limit;
  j["time"] = t.time;
  j["d"] = t.d;
  nlohmann::json theta_deg = nlohmann::json::array();
  for (double v : t.theta) theta_deg.push_back(v * common::kDegPerRad);
  j["theta_deg"] = std::move(theta_deg);
  j["reward"] = t.reward;
  j["torque"] = per_joint(t.torque, n, t.joints);
  j["joint_angle"] = per_joint(t.joint_angle, n, t.joints);
  j["joint_rate_sq"] = t.joint_rate_sq;
  j["joint_rate_sq_cum"] = t.joint_rate_sq_cum;
  nlohmann::json base_pos = nlohmann::json::array();
  nlohmann::json base_att = nlohmann::json::array();
  nlohmann::json ee_pos = nlohmann::json::array();
  nlohmann::json ee_att = nlohmann::json::array();
  nlohmann::json links = nlohmann::json::array();
  for (int k = 0; k < n; ++k) {
    const auto ks = static_cast<std::size_t>(k);
    base_pos.push_back(vec3(t.base[ks].position));
    base_att.push_back(quat(t.base[ks].orientation));
    ee_pos.push_back(vec3(t.ee[ks].position));
    ee_att.push_back(quat(t.ee[ks].orientation));
    nlohmann::json points = nlohmann::json::array();
    for (int i = 0; i < t.links; ++i) {
      const std::size_t idx = ks * static_cast<std::size_t>(t.links) + static_cast<std::size_t>(i);
      for (int c = 0; c < 3; ++c) points.push_back(t.link_proximal[idx][c]);
      for (int c = 0; c < 3; ++c) points.push_back(t.link_distal[idx][c]);
    }
    links.push_back(std::move(points));
  }
  j["base_position"] = std::move(base_pos);
  j["base_orientation"] = std::move(base_att);
  j["ee_position"] = std::move(ee_pos);
  j["ee_orientation"] = std::move(ee_att);
  j["link_segments"] = std::move(links);  // per sample: proximal xyz, distal xyz, per link
  j["obstacle_flag"] = t.obstacle_flag;
  j["self_collision_flag"] = t.self_collision_flag;
  return j.dump();
}

}  // namespace freefloat::evaluator
