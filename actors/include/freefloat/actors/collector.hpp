// Experience collection: N environments of one scenario (an EnvPool) stepped
// with a policy's actions plus exploration noise, turned into replay
// transitions (one-step, or n-step returns).
//
//   Collector collector(envs::load_scenario("reach"), options);
//   collector.step(act, sink);   // one control step of every env
//
// `act` maps the current observations (envs x obs, one row per env) to
// deterministic actions in [-1, 1]; the collector adds noise (Gaussian or
// Ornstein-Uhlenbeck, one seeded stream per env), clips to [-1, 1], steps the
// pool and hands each finished transition, and each finished episode's
// summary, to the sink. During the first `random_steps` env steps actions are
// uniform in [-1, 1] instead (a common DDPG warm-up that fills the replay
// with varied data before the first update).
// With a decision interval K > 1 (learner::LearnerOptions::decision_interval)
// `act` gives decisions (the network's output without rate feedback), asked
// for on an env's first control step and then every K steps; decision plus
// noise is held for K control steps while held_rate_feedback damps it on
// every step with the current joint rates, and the sink gets one transition
// per decision: (observation at the decision, the held decision, the mean
// reward of its control steps, the observation after the last one), n-step
// sums and gamma per decision. A hold ends early where the episode does.
// Everything is seeded from options.seed: env i uses derive_seed(seed, i)
// (EnvPool), its noise derive_seed(seed ^ kNoiseStream, i). step() allocates
// nothing in steady state.
#pragma once

#include "freefloat/actors/nstep.hpp"
#include "freefloat/envs/env_pool.hpp"
#include "freefloat/learner/options.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace freefloat::actors {

struct CollectorOptions {
  int envs = 8;                                              // environments stepped together
  int threads = 1;                                           // EnvPool worker threads
  std::uint64_t seed = 0;                                    // base seed of envs and noise
  learner::NoiseKind noise = learner::NoiseKind::kGaussian;  // spec §6 "noise on actions"
  double noise_sigma = 0.1;  // Gaussian std, or OU sigma (actions in [-1, 1])
  double ou_theta = 0.15;    // OU mean reversion (Lillicrap et al.)
  double ou_dt = 1.0;        // OU step, in control steps
  // Per-action factor on the noise (learner::LearnerOptions::action_noise_scale);
  // empty = 1 for every action.
  std::vector<double> noise_scale;
  int n_step = 1;                 // n-step returns; 1 = Table 4.1's one-step transitions
  double gamma = 0.99;            // discount used inside n-step sums (spec §6)
  std::int64_t random_steps = 0;  // env steps (all envs together) with uniform random actions
  // Hindsight relabelling (envs/hindsight.hpp, the "future" strategy of
  // Andrychowicz et al.): at each episode's end, every step is also handed to
  // the sink this many times with the target replaced by the EE pose of a
  // uniformly drawn later step of the same episode (one-step transitions,
  // flagged `relabelled`). 0 = off. Not for episodes cut by a divergence.
  int hindsight_goals = 0;
  // Control steps per decision (see the file comment); 1 = every step, as
  // spec §6. Hindsight relabelling needs 1.
  int decision_interval = 1;
  // Used only when decision_interval > 1: one gain per action (action units
  // per rad/s of joint k's rate dq<k+1>, learner.joint_rate_feedback) applied
  // on every control step to the held decision; empty = none. With 1 the
  // act function applies the policy's own feedback.
  std::vector<double> held_rate_feedback;
};

struct EpisodeSummary {
  int env = 0;
  std::int64_t episode = 0;  // index of the episode within its env
  double episode_return = 0.0;
  int length = 0;
  bool success = false;        // spec §6, at the end of the episode
  bool capture_avoid = false;  // success and no obstacle contact
  double min_d = 0.0;          // m
  double min_theta = 0.0;      // rad
  double final_d = 0.0;        // m
  // The physics ran away in the last step (envs::StepInfo::diverged): the
  // env cut the episode short (truncated), so its figures are not a policy's
  // result but a sign of torques or rates beyond what the physics integrates.
  bool diverged = false;
};

class TransitionSink {
 public:
  virtual ~TransitionSink() = default;
  // Pointers are valid only during the call.
  virtual void add(const actors::NStepTransition& transition) = 0;
  virtual void episode_end(const EpisodeSummary& /*summary*/) {}
};

using ActFunction =
    std::function<void(const envs::RowMatrixXf& observations, envs::RowMatrixXf& actions)>;

class Collector {
 public:
  // Throws std::invalid_argument naming a bad option.
  Collector(const envs::ScenarioConfig& scenario, const CollectorOptions& options);
  ~Collector();
  Collector(const Collector&) = delete;
  Collector& operator=(const Collector&) = delete;

  int envs() const;
  int observation_size() const;
  int action_size() const;
  const envs::EnvPool& pool() const;

  // One control step of every env (see the file comment).
  void step(const ActFunction& act, TransitionSink& sink);

  std::int64_t env_steps() const;               // all envs together
  std::int64_t episodes() const;                // finished episodes, all envs together
  std::int64_t diverged_episodes() const;       // of those, ended by a physics divergence
  std::int64_t relabelled_transitions() const;  // hindsight copies handed to the sink
  // The training curriculum (envs::TrainingCurriculum in the scenario): the
  // level of the next resets (1 without a curriculum) and how often it rose.
  double curriculum_level() const;
  std::int64_t curriculum_raises() const;
  // The observations the next step() acts on (envs x obs).
  const envs::RowMatrixXf& observations() const;

 private:
  void step_held(const ActFunction& act, TransitionSink& sink);  // decision_interval > 1
  void finish_episode(int env, TransitionSink& sink);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::actors
