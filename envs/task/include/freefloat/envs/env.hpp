// One free-floating manipulator task environment, Gymnasium-shaped (spec §3-§6).
//
//   Env env(load_scenario("reach"));
//   Eigen::VectorXf obs(env.observation_size());  StepInfo info;
//   env.reset(seed, obs, info);
//   while (!info.terminated && !info.truncated) env.step(action, obs, info);
//
// reset(seed) -> (obs, info); step(action) -> (obs, reward, terminated,
// truncated, info), with reward/terminated/truncated inside StepInfo. The
// Ref-taking overloads allocate nothing; the value-returning ones are for
// tests and scripts. Actions are float in [-1, 1] per joint, scaled by the
// model's torque limits; values outside are clamped and counted in
// StepInfo::clamped_actions; NaN (or a wrong size) throws std::invalid_argument.
// The episode-step limit truncates (truncated = true, terminated = false).
// Termination only on the scenario's terminate_on flags (default none).
// If the physics runs away (Physics::diverged: a non-finite state, or a body
// turning faster than even the adaptive substeps can follow), the episode
// ends there with truncated = true and info.diverged = true; the state and
// reward are those of the last good substep. Callers should count these.
// The same seed gives the same episode in any process.
#pragma once

#include "freefloat/envs/observation.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/reward.hpp"
#include "freefloat/envs/scenario.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>

namespace freefloat::envs {

struct StepInfo {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  RewardTerms terms;  // every term, true d and ϑ, collision flags, success now

  int step = 0;              // control steps taken in this episode
  bool diverged = false;     // the physics ran away in this step (then truncated too)
  int physics_substeps = 0;  // ODE substeps of this step (more than the preset's when adaptive)
  int clamped_actions = 0;   // action components clamped to [-1, 1] in this step
  std::uint64_t episode_seed = 0;
  int reset_redraws = 0;  // initial draws rejected at this episode's reset

  // Episode statistics so far (spec §6: report min d and min ϑ per episode).
  double min_d = 0.0;
  double min_theta = 0.0;
  bool obstacle_contact_in_episode = false;
  bool self_collision_in_episode = false;
  // Spec §6 "capture + avoid obstacle": terms.success and no obstacle contact so far.
  bool success_and_avoid = false;
};

class Env {
 public:
  // Builds the model and physics of the scenario (validated; throws
  // std::invalid_argument / common::ConfigError on an invalid one).
  explicit Env(const ScenarioConfig& scenario);
  ~Env();
  Env(Env&&) noexcept;
  Env& operator=(Env&&) noexcept;
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  int observation_size() const;
  int action_size() const;
  const ObservationLayout& observation_layout() const;
  const ScenarioConfig& scenario() const;
  const ModelDescription& model() const;

  // Starts an episode from `seed`. obs must have observation_size() entries.
  void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXf> obs, StepInfo& info);
  // Applies action (action_size() entries in [-1, 1]) for one control step.
  // Calling step() before reset() or after the episode ended throws std::logic_error.
  void step(const Eigen::Ref<const Eigen::VectorXf>& action, Eigen::Ref<Eigen::VectorXf> obs,
            StepInfo& info);

  struct Reset {
    Eigen::VectorXf obs;
    StepInfo info;
  };
  struct Step {
    Eigen::VectorXf obs;
    double reward = 0.0;
    bool terminated = false;
    bool truncated = false;
    StepInfo info;
  };
  Reset reset(std::uint64_t seed);
  Step step(const Eigen::VectorXf& action);

  // The true (noise-free) state after the last reset/step.
  const ArmState& arm_state() const;
  const InitialConditions& initial_conditions() const;
  // Physics substeps per control step of the preset (for benchmarks); the
  // adaptive split can use more, see StepInfo::physics_substeps.
  int physics_substeps() const;
  // Why the physics diverged in the last step (empty unless info.diverged).
  const std::string& divergence_message() const;
  // The training curriculum's level for the resets that follow
  // (ScenarioSampler::set_curriculum_level; throws outside [0, 1]).
  void set_curriculum_level(double level);
  double curriculum_level() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::envs
