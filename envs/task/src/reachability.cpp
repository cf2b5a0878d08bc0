#include "freefloat/envs/reachability.hpp"

#include "freefloat/common/random.hpp"
#include "reach_ik.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace freefloat::envs {
namespace {

// Env::reset(seed) draws its initial conditions from derive_seed(seed, 0)
// (env.cpp, the draw stream); tested against Env in reachability_test.cpp.
constexpr std::uint64_t kEnvDrawStream = 0;
// The search's own random starts, independent of the scenario's streams.
constexpr std::uint64_t kSearchStream = 0x7265616368ULL;  // "reach"

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

ReachabilityReport reachability(const ScenarioConfig& scenario_in,
                                const ReachabilityOptions& options) {
  if (options.samples < 1) {
    throw std::invalid_argument("reachability: samples must be >= 1, got " +
                                std::to_string(options.samples));
  }
  if (options.random_starts < 0) {
    throw std::invalid_argument("reachability: random_starts must be >= 0, got " +
                                std::to_string(options.random_starts));
  }
  const ScenarioConfig scenario = evaluation_scenario(scenario_in);
  const ModelDescription model = scenario_model(scenario);
  ScenarioSampler sampler(scenario, model);  // validates the scenario against the model
  detail::ReachSolver solver(model, scenario.reward, scenario.obstacle_radius);

  ReachabilityReport report;
  report.scenario = scenario.name;
  report.model = model.name;
  report.seed = options.seed;
  report.samples = options.samples;
  report.random_starts = options.random_starts;
  report.d0 = scenario.reward.d0;
  report.theta0 = scenario.reward.theta0;
  report.success_needs_orientation = scenario.reward.success_needs_orientation;
  report.episodes.reserve(static_cast<std::size_t>(options.samples));

  InitialConditions ic;
  detail::ReachCandidate best;
  int reachable = 0;
  for (int i = 0; i < options.samples; ++i) {
    EpisodeReachability e;
    e.index = i;
    e.env_seed = common::derive_seed(options.seed, static_cast<std::uint64_t>(i));
    sampler.draw(common::derive_seed(e.env_seed, kEnvDrawStream), ic);
    detail::ReachTask task;
    task.target = ic.target;
    task.has_obstacle = ic.has_obstacle;
    task.obstacle = ic.obstacle;
    common::Rng rng(common::derive_seed(e.env_seed, kSearchStream));
    solver.solve(task, options.random_starts, rng, best);
    e.target = ic.target;
    e.has_obstacle = ic.has_obstacle;
    e.obstacle = ic.obstacle;
    e.q = best.q;
    e.d = best.d;
    e.theta = best.theta;
    e.collision_free = best.collision_free;
    e.reachable = best.collision_free && best.success;
    reachable += e.reachable ? 1 : 0;
    report.episodes.push_back(e);
    if (options.progress) options.progress(i + 1, options.samples);
  }
  std::vector<double> thetas;
  std::vector<double> ds;
  for (const auto& e : report.episodes) {
    thetas.push_back(e.theta);
    ds.push_back(e.d);
  }
  report.reachable_fraction = static_cast<double>(reachable) / options.samples;
  report.median_best_theta = median(thetas);
  report.worst_best_theta = *std::max_element(thetas.begin(), thetas.end());
  report.median_best_d = median(ds);
  report.worst_best_d = *std::max_element(ds.begin(), ds.end());
  return report;
}

}  // namespace freefloat::envs
