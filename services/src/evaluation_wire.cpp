#include "evaluation_wire.hpp"

namespace freefloat::services {

void evaluation_to_wire(const evaluator::EvalSummary& eval, proto::EvaluationSummary& out) {
  out.Clear();
  out.set_scenario(eval.scenario);
  out.set_episodes(static_cast<std::uint32_t>(eval.episodes));
  out.set_success_rate(eval.success_rate);
  out.set_capture_avoid_rate(eval.capture_avoid_rate);
  out.set_min_d_mean(eval.min_d_mean);
  out.set_min_theta_deg_mean(eval.min_theta_deg_mean);
  out.set_final_d_mean(eval.final_d_mean);
  out.set_return_mean(eval.return_mean);
  out.set_joint_rate_sq_mean(eval.joint_rate_sq_mean);
  out.set_time_to_capture_mean(eval.time_to_capture_mean);
  out.set_diverged_episodes(static_cast<std::uint32_t>(eval.diverged_episodes));
  for (const evaluator::EpisodeResult& r : eval.results) {
    proto::EpisodeEvaluation* e = out.add_results();
    e->set_seed(r.seed);
    e->set_steps(static_cast<std::uint32_t>(r.steps));
    e->set_episode_return(r.episode_return);
    e->set_success(r.success);
    e->set_capture_avoid(r.capture_avoid);
    e->set_obstacle_contact(r.obstacle_contact);
    e->set_self_collision(r.self_collision);
    e->set_diverged(r.diverged);
    e->set_final_d(r.final_d);
    e->set_final_theta(r.final_theta);
    e->set_min_d(r.min_d);
    e->set_min_theta(r.min_theta);
    e->set_joint_rate_sq(r.joint_rate_sq);
    e->set_time_to_capture(r.time_to_capture);
    for (int k = 0; k < 3; ++k) e->add_target_position(r.target_position[k]);
    if (r.has_obstacle) {
      for (int k = 0; k < 3; ++k) e->add_obstacle_position(r.obstacle_position[k]);
    }
  }
}

evaluator::EvalSummary evaluation_from_wire(const proto::EvaluationSummary& w) {
  evaluator::EvalSummary eval;
  eval.scenario = w.scenario();
  eval.episodes = static_cast<int>(w.episodes());
  eval.success_rate = w.success_rate();
  eval.capture_avoid_rate = w.capture_avoid_rate();
  eval.min_d_mean = w.min_d_mean();
  eval.min_theta_deg_mean = w.min_theta_deg_mean();
  eval.final_d_mean = w.final_d_mean();
  eval.return_mean = w.return_mean();
  eval.joint_rate_sq_mean = w.joint_rate_sq_mean();
  eval.time_to_capture_mean = w.time_to_capture_mean();
  eval.diverged_episodes = static_cast<int>(w.diverged_episodes());
  eval.results.reserve(static_cast<std::size_t>(w.results_size()));
  for (const proto::EpisodeEvaluation& e : w.results()) {
    evaluator::EpisodeResult r;
    r.seed = e.seed();
    r.steps = static_cast<int>(e.steps());
    r.episode_return = e.episode_return();
    r.success = e.success();
    r.capture_avoid = e.capture_avoid();
    r.obstacle_contact = e.obstacle_contact();
    r.self_collision = e.self_collision();
    r.diverged = e.diverged();
    r.final_d = e.final_d();
    r.final_theta = e.final_theta();
    r.min_d = e.min_d();
    r.min_theta = e.min_theta();
    r.joint_rate_sq = e.joint_rate_sq();
    r.time_to_capture = e.time_to_capture();
    for (int k = 0; k < 3 && k < e.target_position_size(); ++k)
      r.target_position[k] = e.target_position(k);
    r.has_obstacle = e.obstacle_position_size() == 3;
    for (int k = 0; k < e.obstacle_position_size() && k < 3; ++k)
      r.obstacle_position[k] = e.obstacle_position(k);
    eval.results.push_back(r);
  }
  return eval;
}

}  // namespace freefloat::services
