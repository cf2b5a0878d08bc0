#include "freefloat/evaluator/evaluate.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace freefloat::evaluator {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

EpisodeResult run_episode(const policy::Policy& policy, policy::PolicyWorkspace& workspace,
                          envs::Env& env, std::uint64_t seed, Eigen::VectorXf& obs,
                          Eigen::VectorXf& action) {
  EpisodeResult result;
  result.seed = seed;
  envs::StepInfo info;
  env.reset(seed, obs, info);
  double final_time = 0.0;
  int capture_start_step = -1;
  while (!info.terminated && !info.truncated) {
    policy.act(obs, action, workspace);
    env.step(action, obs, info);
    result.episode_return += info.reward;
    const auto& state = env.arm_state();
    result.joint_rate_sq += state.dq.squaredNorm();
    if (info.terms.success) {
      if (capture_start_step < 0) capture_start_step = info.step;
    } else {
      capture_start_step = -1;
    }
    final_time = state.time;
  }
  result.steps = info.step;
  result.success = info.terms.success;
  result.obstacle_contact = info.obstacle_contact_in_episode;
  result.self_collision = info.self_collision_in_episode;
  result.capture_avoid = result.success && !result.obstacle_contact;
  result.final_d = info.terms.d;
  result.final_theta = info.terms.theta;
  result.min_d = info.min_d;
  result.min_theta = info.min_theta;
  if (result.success && capture_start_step > 0 && result.steps > 0) {
    // Control steps are of equal length; the condition first held (for good)
    // at the end of step capture_start_step.
    result.time_to_capture = final_time * capture_start_step / result.steps;
  }
  return result;
}

}  // namespace

EvalSummary evaluate(const policy::Policy& policy, const envs::ScenarioConfig& scenario,
                     const SuiteOptions& suite, const Progress& progress) {
  if (suite.episodes <= 0) {
    throw std::invalid_argument("evaluation suite needs at least one episode, got " +
                                std::to_string(suite.episodes));
  }
  envs::Env env(scenario);
  if (env.observation_size() != policy.observation_size() ||
      env.action_size() != policy.action_size()) {
    throw std::invalid_argument(
        "policy does not fit scenario '" + scenario.name + "': the policy takes " +
        std::to_string(policy.observation_size()) + " observations and gives " +
        std::to_string(policy.action_size()) + " actions, the scenario has " +
        std::to_string(env.observation_size()) + " and " + std::to_string(env.action_size()));
  }
  auto workspace = policy.make_workspace(1);
  Eigen::VectorXf obs(env.observation_size());
  Eigen::VectorXf action(env.action_size());

  EvalSummary summary;
  summary.scenario = scenario.name;
  summary.episodes = suite.episodes;
  summary.results.reserve(static_cast<std::size_t>(suite.episodes));
  int successes = 0;
  int captures = 0;
  double capture_time_sum = 0.0;
  for (int i = 0; i < suite.episodes; ++i) {
    const std::uint64_t seed = common::derive_seed(suite.seed, static_cast<std::uint64_t>(i));
    EpisodeResult r = run_episode(policy, workspace, env, seed, obs, action);
    successes += r.success ? 1 : 0;
    captures += r.capture_avoid ? 1 : 0;
    if (r.success && r.time_to_capture >= 0.0) capture_time_sum += r.time_to_capture;
    summary.min_d_mean += r.min_d;
    summary.min_theta_deg_mean += r.min_theta * kRadToDeg;
    summary.final_d_mean += r.final_d;
    summary.return_mean += r.episode_return;
    summary.joint_rate_sq_mean += r.joint_rate_sq;
    summary.results.push_back(r);
    if (progress) progress(i + 1, suite.episodes);
  }
  const double n = suite.episodes;
  summary.success_rate = successes / n;
  summary.capture_avoid_rate = captures / n;
  summary.min_d_mean /= n;
  summary.min_theta_deg_mean /= n;
  summary.final_d_mean /= n;
  summary.return_mean /= n;
  summary.joint_rate_sq_mean /= n;
  summary.time_to_capture_mean = successes > 0 ? capture_time_sum / successes : -1.0;
  return summary;
}

std::string to_json(const EvalSummary& s, bool with_episodes) {
  nlohmann::json j;
  j["scenario"] = s.scenario;
  j["episodes"] = s.episodes;
  j["success_rate"] = s.success_rate;
  j["capture_avoid_rate"] = s.capture_avoid_rate;
  j["min_d_mean"] = s.min_d_mean;
  j["min_theta_deg_mean"] = s.min_theta_deg_mean;
  j["final_d_mean"] = s.final_d_mean;
  j["return_mean"] = s.return_mean;
  j["joint_rate_sq_mean"] = s.joint_rate_sq_mean;
  j["time_to_capture_mean"] = s.time_to_capture_mean;
  if (with_episodes) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : s.results) {
      list.push_back({{"seed", r.seed},
                      {"steps", r.steps},
                      {"return", r.episode_return},
                      {"success", r.success},
                      {"capture_avoid", r.capture_avoid},
                      {"obstacle_contact", r.obstacle_contact},
                      {"self_collision", r.self_collision},
                      {"final_d", r.final_d},
                      {"final_theta_deg", r.final_theta * kRadToDeg},
                      {"min_d", r.min_d},
                      {"min_theta_deg", r.min_theta * kRadToDeg},
                      {"joint_rate_sq", r.joint_rate_sq},
                      {"time_to_capture", r.time_to_capture}});
    }
    j["per_episode"] = std::move(list);
  }
  return j.dump();
}

std::string to_text(const EvalSummary& s) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(3);
  out << "scenario            " << s.scenario << "\n"
      << "episodes            " << s.episodes << "\n"
      << "success             " << std::setprecision(1) << 100.0 * s.success_rate << " %\n"
      << "capture + avoid     " << 100.0 * s.capture_avoid_rate << " %\n"
      << std::setprecision(3) << "min d (mean)        " << s.min_d_mean << " m\n"
      << std::setprecision(2) << "min theta (mean)    " << s.min_theta_deg_mean << " deg\n"
      << std::setprecision(3) << "final d (mean)      " << s.final_d_mean << " m\n"
      << "return (mean)       " << s.return_mean << "\n"
      << "sum dq^2 (mean)     " << s.joint_rate_sq_mean << " rad^2/s^2\n";
  if (s.time_to_capture_mean >= 0.0) {
    out << "time to capture     " << s.time_to_capture_mean << " s (successful episodes)\n";
  }
  return out.str();
}

}  // namespace freefloat::evaluator
