// `freefloat bench env` (spec §3 speed targets) and `freefloat env-episode`
// (plays one seeded episode and prints it, for cross-process determinism
// checks and for inspecting a scenario).
#include "commands.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/env_pool.hpp"
#include "freefloat/envs/scenario.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <sys/resource.h>

namespace freefloat::app {
namespace {

struct BenchEnvOptions {
  std::string model;  // empty: the scenario's
  std::string scenario = "reach";
  std::string physics;  // empty: the scenario's
  double seconds = 5.0;
  int threads = 1;
  int envs = 1;
  std::uint64_t seed = 1;
  std::vector<std::string> overrides;
};

envs::ScenarioConfig resolve(const std::string& name, const std::string& model,
                             const std::string& physics, const std::vector<std::string>& sets) {
  envs::ScenarioConfig s = envs::load_scenario(name);
  std::vector<std::string> all;
  if (!model.empty()) all.push_back("model=" + model);
  if (!physics.empty()) all.push_back("physics=" + physics);
  all.insert(all.end(), sets.begin(), sets.end());
  if (!all.empty()) {
    envs::apply_scenario_overrides(s, envs::overrides_from_assignments(all), "command line");
  }
  envs::validate_scenario(s, envs::scenario_model(s));
  return s;
}

double process_cpu_seconds() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

void run_bench_env(const BenchEnvOptions& o) {
  const envs::ScenarioConfig scenario = resolve(o.scenario, o.model, o.physics, o.overrides);
  envs::EnvPool pool(scenario, {.num_envs = o.envs, .threads = o.threads, .seed = o.seed});
  // Uniform random actions in [-1, 1], drawn fresh every step as a random
  // policy would (~20 ns per env step, under 0.1 % of it). An earlier
  // version cycled a bank of 64 draws: that repeats a non-zero mean torque
  // and spins the wrist up far faster than any policy.
  common::Rng rng(o.seed);
  envs::RowMatrixXf actions(pool.size(), pool.action_size());
  const auto draw = [&] {
    for (Eigen::Index i = 0; i < actions.size(); ++i)
      actions.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  };
  pool.reset();
  for (int w = 0; w < 20; ++w) {  // warm-up
    draw();
    pool.step(actions);
  }
  using Clock = std::chrono::steady_clock;
  const double cpu_start = process_cpu_seconds();
  const auto start = Clock::now();
  const auto until = start + std::chrono::duration<double>(o.seconds);
  std::int64_t batches = 0;
  std::int64_t episodes_before = 0;
  for (int i = 0; i < pool.size(); ++i) episodes_before += pool.episodes_done(i);
  const std::int64_t diverged_before = pool.diverged_episodes();
  // Substeps actually used: the adaptive split (PhysicsOptions) raises them
  // when a link spins fast, which random torques do.
  std::int64_t substeps = 0;
  int max_substeps = 0;
  auto now = start;
  while (now < until) {
    for (int k = 0; k < 10; ++k) {
      draw();
      pool.step(actions);
      for (const envs::StepInfo& info : pool.infos()) {
        substeps += info.physics_substeps;
        max_substeps = std::max(max_substeps, info.physics_substeps);
      }
    }
    batches += 10;
    now = Clock::now();
  }
  const double elapsed = std::chrono::duration<double>(now - start).count();
  const double cpu = process_cpu_seconds() - cpu_start;
  std::int64_t episodes = -episodes_before;
  for (int i = 0; i < pool.size(); ++i) episodes += pool.episodes_done(i);
  const double steps = static_cast<double>(batches) * pool.size();
  nlohmann::json j;
  j["bench"] = "env";
  j["scenario"] = scenario.name;
  j["model"] = scenario.model;
  j["physics"] = scenario.physics;
  j["physics_substeps"] = pool.env(0).physics_substeps();
  j["control_dt_s"] = 0.025;
  j["threads"] = pool.threads();
  j["envs"] = pool.size();
  j["seconds"] = elapsed;
  j["env_steps"] = static_cast<std::int64_t>(steps);
  j["episodes"] = episodes;
  // Episodes the physics ended by divergence (Physics::diverged); never silent.
  j["diverged_episodes"] = pool.diverged_episodes() - diverged_before;
  j["mean_physics_substeps"] = static_cast<double>(substeps) / steps;
  j["max_physics_substeps"] = max_substeps;
  j["env_steps_per_s"] = steps / elapsed;
  j["us_per_env_step_per_thread"] = 1e6 * elapsed * pool.threads() / steps;
  // CPU time of the whole process (all threads, user + system): on a shared
  // host the wall-clock speed-up over threads is capped by the cores the
  // process actually got (cpu_cores_used); env_steps_per_cpu_s says whether
  // the work itself grows with the thread count (hand-off, spinning, cache).
  j["cpu_seconds"] = cpu;
  j["cpu_cores_used"] = cpu / elapsed;
  j["env_steps_per_cpu_s"] = cpu > 0 ? steps / cpu : 0.0;
  std::cout << j.dump() << std::endl;
}

struct EpisodeOptions {
  std::string scenario = "reach";
  std::uint64_t seed = 0;
  int steps = 10;
  std::vector<std::string> overrides;
};

// Prints the initial conditions, then one JSON line per step with the reward
// and the observation; actions are a fixed function of the step index so the
// output depends only on (scenario, seed, steps).
void run_env_episode(const EpisodeOptions& o) {
  const envs::ScenarioConfig scenario = resolve(o.scenario, "", "", o.overrides);
  envs::Env env(scenario);
  auto r = env.reset(o.seed);
  const auto& ic = env.initial_conditions();
  nlohmann::json head;
  head["scenario"] = scenario.name;
  head["seed"] = o.seed;
  head["q0"] = std::vector<double>(ic.q.data(), ic.q.data() + ic.q.size());
  head["target"] = {ic.target.position.x(),    ic.target.position.y(),    ic.target.position.z(),
                    ic.target.orientation.w(), ic.target.orientation.x(), ic.target.orientation.y(),
                    ic.target.orientation.z()};
  head["obstacle"] = ic.has_obstacle
                         ? nlohmann::json{ic.obstacle.x(), ic.obstacle.y(), ic.obstacle.z()}
                         : nlohmann::json();
  head["redraws"] = ic.redraws;
  head["obs"] = std::vector<float>(r.obs.data(), r.obs.data() + r.obs.size());
  std::cout << head.dump() << "\n";
  Eigen::VectorXf action(env.action_size());
  for (int k = 0; k < o.steps; ++k) {
    for (int i = 0; i < action.size(); ++i)
      action[i] = static_cast<float>(((k + i) % 5) - 2) * 0.5f;
    auto s = env.step(action);
    nlohmann::json line;
    line["step"] = k + 1;
    line["reward"] = s.reward;
    line["d"] = s.info.terms.d;
    line["theta"] = s.info.terms.theta;
    line["terminated"] = s.terminated;
    line["truncated"] = s.truncated;
    line["obs"] = std::vector<float>(s.obs.data(), s.obs.data() + s.obs.size());
    std::cout << line.dump() << "\n";
    if (s.terminated || s.truncated) break;
  }
  std::cout.flush();
}

}  // namespace

void register_envs_commands(CLI::App& app, CLI::App& bench) {
  auto bo = std::make_shared<BenchEnvOptions>();
  CLI::App* b = bench.add_subcommand(
      "env",
      "Control steps per second of the env pool (25 ms steps, reward, observation and "
      "collision checks included); prints one JSON line");
  b->add_option("--model", bo->model, "Model name or path (default: the scenario's)");
  b->add_option("--scenario", bo->scenario, "Scenario name or path")->capture_default_str();
  b->add_option("--seconds", bo->seconds, "Timed duration")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  b->add_option("--threads", bo->threads, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  b->add_option("--envs", bo->envs, "Environments in the pool")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  b->add_option("--physics", bo->physics, "Physics preset (default: the scenario's)")
      ->check(CLI::IsMember({"default", "fast"}));
  b->add_option("--seed", bo->seed, "Base seed")->capture_default_str();
  b->add_option("--set", bo->overrides, "Scenario override key=value (e.g. reward.p_j=0.005)");
  b->callback([bo] { run_bench_env(*bo); });

  auto eo = std::make_shared<EpisodeOptions>();
  CLI::App* e = app.add_subcommand(
      "env-episode",
      "Play one seeded episode of a scenario with a fixed action pattern and print "
      "it as JSON lines (initial conditions, then reward and observation per step)");
  e->add_option("--scenario", eo->scenario, "Scenario name or path")->capture_default_str();
  e->add_option("--seed", eo->seed, "Episode seed")->capture_default_str();
  e->add_option("--steps", eo->steps, "Steps to play")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  e->add_option("--set", eo->overrides, "Scenario override key=value (e.g. noise.kind=gaussian)");
  e->callback([eo] { run_env_episode(*eo); });
}

}  // namespace freefloat::app
