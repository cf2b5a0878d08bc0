#include "freefloat/evaluator/evaluate.hpp"

#include "episode.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/units.hpp"
#include "freefloat/envs/env.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace freefloat::evaluator {

namespace {}  // namespace

namespace detail {

namespace {

void record_sample(const envs::Env& env, const envs::StepInfo& info, const Eigen::VectorXf* action,
                   double rate_sq_cum, EpisodeTrace& tr) {
  const auto& state = env.arm_state();
  tr.time.push_back(state.time);
  tr.d.push_back(info.terms.d);
  tr.theta.push_back(info.terms.theta);
  tr.reward.push_back(action ? info.reward : 0.0);
  for (int j = 0; j < tr.joints; ++j) {
    // The env clamps actions to [-1, 1] before scaling by the limits.
    const double a = action ? std::clamp(static_cast<double>((*action)[j]), -1.0, 1.0) : 0.0;
    tr.torque.push_back(a * tr.torque_limit[static_cast<std::size_t>(j)]);
    tr.joint_angle.push_back(state.q[j]);
  }
  tr.joint_rate_sq.push_back(state.dq.squaredNorm());
  tr.joint_rate_sq_cum.push_back(rate_sq_cum);
  tr.base.push_back(state.base);
  tr.ee.push_back(state.ee);
  for (int i = 0; i < tr.links; ++i) {
    tr.link_proximal.emplace_back(state.link_proximal.col(i));
    tr.link_distal.emplace_back(state.link_distal.col(i));
  }
  tr.obstacle_flag.push_back(info.terms.obstacle_flag ? 1 : 0);
  tr.self_collision_flag.push_back(info.terms.self_collision_flag ? 1 : 0);
}

void start_trace(const envs::Env& env, EpisodeTrace& tr) {
  const auto& scenario = env.scenario();
  const auto& model = env.model();
  const auto& ic = env.initial_conditions();
  tr.scenario = scenario.name;
  tr.model = model.name;
  tr.joints = env.action_size();
  tr.links = env.arm_state().link_count;
  tr.target = ic.target;
  tr.has_obstacle = ic.has_obstacle;
  tr.obstacle = ic.obstacle;
  tr.obstacle_radius = scenario.obstacle_radius;
  tr.cone = scenario.reward.cone;
  tr.cone_penalised = scenario.reward.p_cone != 0.0;
  tr.d0 = scenario.reward.d0;
  tr.theta0 = scenario.reward.theta0;
  tr.success_needs_orientation = scenario.reward.success_needs_orientation;
  tr.base_size = model.base.size;
  tr.link_radius.clear();
  for (const auto& link : model.links) tr.link_radius.push_back(link.radius);
  const envs::JointVector limits = model.torque_limits();
  tr.torque_limit.assign(limits.data(), limits.data() + limits.size());
  const auto n = static_cast<std::size_t>(scenario.episode_steps + 1);
  tr.time.reserve(n);
  tr.d.reserve(n);
  tr.theta.reserve(n);
  tr.reward.reserve(n);
  tr.torque.reserve(n * static_cast<std::size_t>(tr.joints));
  tr.joint_angle.reserve(n * static_cast<std::size_t>(tr.joints));
  tr.joint_rate_sq.reserve(n);
  tr.joint_rate_sq_cum.reserve(n);
  tr.base.reserve(n);
  tr.ee.reserve(n);
  tr.link_proximal.reserve(n * static_cast<std::size_t>(tr.links));
  tr.link_distal.reserve(n * static_cast<std::size_t>(tr.links));
}

}  // namespace

void check_fits(const policy::Policy& policy, const envs::Env& env,
                const envs::ScenarioConfig& scenario) {
  if (env.observation_size() != policy.observation_size() ||
      env.action_size() != policy.action_size()) {
    throw std::invalid_argument(
        "policy does not fit scenario '" + scenario.name + "': the policy takes " +
        std::to_string(policy.observation_size()) + " observations and gives " +
        std::to_string(policy.action_size()) + " actions, the scenario has " +
        std::to_string(env.observation_size()) + " and " + std::to_string(env.action_size()));
  }
}

EpisodeResult run_episode(const policy::Policy& policy, policy::PolicyWorkspace& workspace,
                          envs::Env& env, std::uint64_t seed, Eigen::VectorXf& obs,
                          Eigen::VectorXf& action, EpisodeTrace* trace) {
  EpisodeResult result;
  result.seed = seed;
  envs::StepInfo info;
  env.reset(seed, obs, info);
  const auto& ic = env.initial_conditions();
  result.target_position = ic.target.position;
  result.has_obstacle = ic.has_obstacle;
  if (ic.has_obstacle) result.obstacle_position = ic.obstacle;
  if (trace) {
    start_trace(env, *trace);
    record_sample(env, info, nullptr, 0.0, *trace);
  }
  double final_time = 0.0;
  int capture_start_step = -1;
  policy::Controller controller(policy);  // holds decisions of a decision interval > 1
  while (!info.terminated && !info.truncated) {
    controller.act(obs, action, workspace);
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
    if (trace) record_sample(env, info, &action, result.joint_rate_sq, *trace);
  }
  result.steps = info.step;
  result.success = info.terms.success;
  result.obstacle_contact = info.obstacle_contact_in_episode;
  result.self_collision = info.self_collision_in_episode;
  result.diverged = info.diverged;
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
  if (trace) {
    trace->result = result;
    trace->control_dt = result.steps > 0 ? final_time / result.steps : 0.0;
  }
  return result;
}

nlohmann::json episode_json(const EpisodeResult& r) {
  nlohmann::json e = {
      {"seed", r.seed},
      {"steps", r.steps},
      {"return", r.episode_return},
      {"success", r.success},
      {"capture_avoid", r.capture_avoid},
      {"obstacle_contact", r.obstacle_contact},
      {"self_collision", r.self_collision},
      {"diverged", r.diverged},
      {"final_d", r.final_d},
      {"final_theta_deg", r.final_theta * common::kDegPerRad},
      {"min_d", r.min_d},
      {"min_theta_deg", r.min_theta * common::kDegPerRad},
      {"joint_rate_sq", r.joint_rate_sq},
      {"time_to_capture", r.time_to_capture},
      {"target", {r.target_position.x(), r.target_position.y(), r.target_position.z()}}};
  if (r.has_obstacle) {
    e["obstacle"] = {r.obstacle_position.x(), r.obstacle_position.y(), r.obstacle_position.z()};
  }
  return e;
}

}  // namespace detail

EvalSummary evaluate(const policy::Policy& policy, const envs::ScenarioConfig& scenario,
                     const SuiteOptions& suite, const Progress& progress) {
  if (suite.episodes <= 0) {
    throw std::invalid_argument("evaluation suite needs at least one episode, got " +
                                std::to_string(suite.episodes));
  }
  // Evaluation suites start from the spec §5 initial conditions, whatever the actors train on.
  envs::Env env(envs::evaluation_scenario(scenario));
  detail::check_fits(policy, env, scenario);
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
    EpisodeResult r = detail::run_episode(policy, workspace, env, seed, obs, action, nullptr);
    successes += r.success ? 1 : 0;
    captures += r.capture_avoid ? 1 : 0;
    summary.diverged_episodes += r.diverged ? 1 : 0;
    if (r.success && r.time_to_capture >= 0.0) capture_time_sum += r.time_to_capture;
    summary.min_d_mean += r.min_d;
    summary.min_theta_deg_mean += r.min_theta * common::kDegPerRad;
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
  j["diverged_episodes"] = s.diverged_episodes;
  if (with_episodes) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : s.results) list.push_back(detail::episode_json(r));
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
  // Always printed: "0" says the physics held for the whole suite.
  out << "diverged            " << s.diverged_episodes << " of " << s.episodes
      << " episodes (physics ran away; cut short)\n";
  return out.str();
}

}  // namespace freefloat::evaluator
