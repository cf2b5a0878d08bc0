#include "freefloat/actors/collector.hpp"

#include "freefloat/actors/noise.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/hindsight.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::actors {

namespace {

// Separates the noise seeds from the env seeds derived from the same base.
constexpr std::uint64_t kNoiseStream = 0x6E6F697365ULL;       // "noise"
constexpr std::uint64_t kRandomActionStream = 0x72616E64ULL;  // "rand"
constexpr std::uint64_t kHindsightStream = 0x68657221ULL;     // "her!"

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("collector: " + what);
}

// The success gate of a training curriculum (envs::TrainingCurriculum):
// judges the episodes begun at the current level in blocks of `window`.
class CurriculumGate {
 public:
  CurriculumGate(const envs::TrainingCurriculum& curriculum, int envs)
      : curriculum_(curriculum),
        level_(curriculum.enabled() ? curriculum.orientation_from : 1.0),
        episode_level_(static_cast<std::size_t>(envs), level_) {}

  double level() const { return level_; }

  // Env i's episode ended; the env's next episode starts at the current level.
  void episode_end(int env, bool success) {
    if (!curriculum_.enabled()) return;
    double& started_at = episode_level_[static_cast<std::size_t>(env)];
    if (started_at == level_) {
      ++judged_;
      if (success) ++passed_;
    }
    started_at = level_;
  }

  // After a step: raises the level when a full block passed the gate; true
  // when it did (then every later reset draws at level()).
  bool advance() {
    if (!curriculum_.enabled() || judged_ < curriculum_.window) return false;
    const bool passed = passed_ >= curriculum_.gate * judged_;
    judged_ = 0;
    passed_ = 0;
    if (!passed || level_ >= 1.0) return false;
    // Snapped to 1 within rounding, so 0.2 + 8 x 0.1 is the whole range, not 0.9999.
    level_ = level_ + curriculum_.step >= 1.0 - 1e-9 ? 1.0 : level_ + curriculum_.step;
    return true;
  }

 private:
  envs::TrainingCurriculum curriculum_;
  double level_;
  std::vector<double> episode_level_;  // the level each env's running episode began at
  int judged_ = 0;
  int passed_ = 0;
};

// One env's current episode of one-step transitions, kept for hindsight
// relabelling at its end. Sized for the scenario's episode length up front.
class HindsightEpisode {
 public:
  HindsightEpisode(int obs_dim, int act_dim, int steps, std::uint64_t seed)
      : obs_(steps, obs_dim),
        next_obs_(steps, obs_dim),
        actions_(steps, act_dim),
        rewards_(static_cast<std::size_t>(steps)),
        scratch_obs_(obs_dim),
        scratch_next_(obs_dim),
        rng_(seed) {}

  void push(const float* obs, const float* action, float reward, const float* next_obs) {
    if (size_ >= obs_.rows()) return;  // longer than the scenario says: keep the first part
    std::copy_n(obs, obs_.cols(), obs_.row(size_).data());
    std::copy_n(action, actions_.cols(), actions_.row(size_).data());
    std::copy_n(next_obs, next_obs_.cols(), next_obs_.row(size_).data());
    rewards_[static_cast<std::size_t>(size_)] = reward;
    ++size_;
  }

  // Emits `goals` relabelled copies of every step; the last step keeps its
  // termination (it never depends on the goal, GoalRelabeler checks that).
  template <typename Emit>
  std::int64_t flush(const envs::GoalRelabeler& relabel, int goals, bool last_terminated,
                     float gamma, Emit&& emit) {
    std::int64_t emitted = 0;
    for (Eigen::Index t = 0; t < size_; ++t) {
      for (int j = 0; j < goals; ++j) {
        const auto future =
            t + static_cast<Eigen::Index>(rng_.below(static_cast<std::uint64_t>(size_ - t)));
        const envs::Pose goal = relabel.achieved_goal(next_obs_.row(future).data());
        std::copy_n(obs_.row(t).data(), obs_.cols(), scratch_obs_.data());
        std::copy_n(next_obs_.row(t).data(), obs_.cols(), scratch_next_.data());
        const float reward = relabel.relabel(scratch_obs_.data(), scratch_next_.data(),
                                             rewards_[static_cast<std::size_t>(t)], goal);
        const bool terminal = last_terminated && t == size_ - 1;
        emit(actors::NStepTransition{scratch_obs_.data(), actions_.row(t).data(), reward,
                                     scratch_next_.data(), terminal ? 0.0f : gamma, true, 0});
        ++emitted;
      }
    }
    size_ = 0;
    return emitted;
  }

  void clear() { size_ = 0; }

 private:
  envs::RowMatrixXf obs_, next_obs_, actions_;
  std::vector<float> rewards_;
  Eigen::VectorXf scratch_obs_, scratch_next_;
  common::Rng rng_;
  Eigen::Index size_ = 0;
};

}  // namespace

struct Collector::Impl {
  Impl(const envs::ScenarioConfig& scenario, const CollectorOptions& o)
      : options(o),
        pool(scenario, envs::EnvPoolOptions{o.envs, o.threads, o.seed}),
        random_rng(common::derive_seed(o.seed ^ kRandomActionStream, 0)),
        curriculum(scenario.training_curriculum, o.envs) {
    const int act = pool.action_size();
    const int obs = pool.observation_size();
    for (int i = 0; i < o.envs; ++i) {
      const std::uint64_t seed =
          common::derive_seed(o.seed ^ kNoiseStream, static_cast<std::uint64_t>(i));
      if (o.noise == learner::NoiseKind::kGaussian) {
        noise.push_back(std::make_unique<actors::GaussianNoise>(act, o.noise_sigma, seed));
      } else {
        noise.push_back(std::make_unique<actors::OrnsteinUhlenbeckNoise>(
            act, o.ou_theta, o.noise_sigma, o.ou_dt, seed));
      }
      nstep.emplace_back(obs, act, o.n_step, o.gamma);
      if (o.hindsight_goals > 0) {
        hindsight.emplace_back(
            obs, act, scenario.episode_steps,
            common::derive_seed(o.seed ^ kHindsightStream, static_cast<std::uint64_t>(i)));
      }
    }
    if (o.hindsight_goals > 0) relabel = std::make_unique<envs::GoalRelabeler>(scenario);
    noise_scale = learner::resolve_per_action(o.noise_scale, "action_noise_scale", act);
    if (o.decision_interval > 1) {
      if (!o.held_rate_feedback.empty()) {
        check(static_cast<int>(o.held_rate_feedback.size()) == act,
              "held_rate_feedback has " + std::to_string(o.held_rate_feedback.size()) +
                  " gains but the action has " + std::to_string(act) + " entries");
        for (int k = 0; k < act; ++k) {
          feedback_gain.push_back(
              static_cast<float>(o.held_rate_feedback[static_cast<std::size_t>(k)]));
          feedback_index.push_back(pool.observation_layout().index("dq" + std::to_string(k + 1)));
        }
      }
      decisions.resize(o.envs, act);
      decision_obs.resize(o.envs, obs);
      hold_reward.assign(static_cast<std::size_t>(o.envs), 0.0);
      hold_steps.assign(static_cast<std::size_t>(o.envs), 0);
    }
    actions.resize(o.envs, act);
    obs_before.resize(o.envs, obs);
    noise_sample.resize(act);
    returns.assign(static_cast<std::size_t>(o.envs), 0.0);
    pool.reset();
  }

  // Called once at the end of every step(), after its episode ends.
  void advance_curriculum() {
    if (curriculum.advance()) {
      pool.set_curriculum_level(curriculum.level());
      ++curriculum_raises;
    }
  }

  // out = clamp(in + scale .* noise of env i, -1, 1); in and out may alias.
  void add_noise(int i, const float* in, float* out) {
    noise[static_cast<std::size_t>(i)]->sample(noise_sample.data());
    for (std::size_t k = 0; k < noise_sample.size(); ++k) {
      out[k] =
          std::clamp(in[k] + static_cast<float>(noise_scale[k]) * noise_sample[k], -1.0f, 1.0f);
    }
  }

  CollectorOptions options;
  envs::EnvPool pool;
  std::vector<std::unique_ptr<actors::ExplorationNoise>> noise;
  std::vector<actors::NStepAccumulator> nstep;
  std::vector<HindsightEpisode> hindsight;  // one per env when hindsight_goals > 0
  std::unique_ptr<envs::GoalRelabeler> relabel;
  envs::RowMatrixXf actions;
  envs::RowMatrixXf obs_before;
  std::vector<float> noise_sample;
  std::vector<double> noise_scale;  // one factor per action
  std::vector<double> returns;
  // Decision interval > 1: each env's held decision (noise included), the
  // observation it was taken on, its reward sum and control steps so far
  // (0 = the next step decides), and the feedback on the held decision.
  envs::RowMatrixXf decisions, decision_obs;
  std::vector<double> hold_reward;
  std::vector<int> hold_steps;
  std::vector<float> feedback_gain;
  std::vector<int> feedback_index;
  common::Rng random_rng;
  std::int64_t env_steps = 0;
  std::int64_t episodes = 0;
  std::int64_t diverged_episodes = 0;
  std::int64_t relabelled = 0;
  CurriculumGate curriculum;
  std::int64_t curriculum_raises = 0;
};

Collector::Collector(const envs::ScenarioConfig& scenario, const CollectorOptions& options) {
  check(options.envs >= 1, "envs must be >= 1, got " + std::to_string(options.envs));
  check(options.threads >= 1, "threads must be >= 1, got " + std::to_string(options.threads));
  check(options.noise_sigma >= 0.0, "noise_sigma must be >= 0");
  check(options.n_step >= 1, "n_step must be >= 1, got " + std::to_string(options.n_step));
  check(options.gamma >= 0.0 && options.gamma <= 1.0, "gamma must be in [0, 1]");
  check(options.random_steps >= 0, "random_steps must be >= 0");
  check(options.hindsight_goals >= 0 && options.hindsight_goals <= 64,
        "hindsight_goals must be in [0, 64], got " + std::to_string(options.hindsight_goals));
  check(options.decision_interval >= 1 && options.decision_interval <= 1000,
        "decision_interval must be in [1, 1000] control steps, got " +
            std::to_string(options.decision_interval));
  check(options.decision_interval == 1 || options.hindsight_goals == 0,
        "hindsight relabelling (hindsight_goals " + std::to_string(options.hindsight_goals) +
            ") works on single control steps; it needs decision_interval 1, got " +
            std::to_string(options.decision_interval));
  impl_ = std::make_unique<Impl>(scenario, options);
}

Collector::~Collector() = default;

int Collector::envs() const { return impl_->pool.size(); }
int Collector::observation_size() const { return impl_->pool.observation_size(); }
int Collector::action_size() const { return impl_->pool.action_size(); }
const envs::EnvPool& Collector::pool() const { return impl_->pool; }
std::int64_t Collector::env_steps() const { return impl_->env_steps; }
std::int64_t Collector::episodes() const { return impl_->episodes; }
std::int64_t Collector::diverged_episodes() const { return impl_->diverged_episodes; }
std::int64_t Collector::relabelled_transitions() const { return impl_->relabelled; }
const envs::RowMatrixXf& Collector::observations() const { return impl_->pool.observations(); }
double Collector::curriculum_level() const { return impl_->curriculum.level(); }
std::int64_t Collector::curriculum_raises() const { return impl_->curriculum_raises; }

void Collector::step(const ActFunction& act, TransitionSink& sink) {
  if (impl_->options.decision_interval > 1) {
    step_held(act, sink);
    return;
  }
  Impl& s = *impl_;
  const int n = s.pool.size();
  const int act_dim = s.pool.action_size();
  s.obs_before = s.pool.observations();
  if (s.env_steps < s.options.random_steps) {
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < act_dim; ++k)
        s.actions(i, k) = static_cast<float>(s.random_rng.uniform(-1.0, 1.0));
    }
  } else {
    act(s.obs_before, s.actions);
    for (int i = 0; i < n; ++i) s.add_noise(i, s.actions.row(i).data(), s.actions.row(i).data());
  }
  s.pool.step(s.actions);
  s.env_steps += n;

  const auto& final_obs = s.pool.final_observations();
  const auto& rewards = s.pool.rewards();
  const auto& terminated = s.pool.terminated();
  const auto& truncated = s.pool.truncated();
  for (int i = 0; i < n; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    s.returns[idx] += rewards[i];
    s.nstep[idx].push(s.obs_before.row(i).data(), s.actions.row(i).data(), rewards[i],
                      final_obs.row(i).data(), terminated[idx] != 0, truncated[idx] != 0,
                      [&sink](const actors::NStepTransition& t) { sink.add(t); });
    if (s.relabel) {
      s.hindsight[idx].push(s.obs_before.row(i).data(), s.actions.row(i).data(), rewards[i],
                            final_obs.row(i).data());
    }
    if (terminated[idx] || truncated[idx]) {
      const envs::StepInfo& info = s.pool.infos()[idx];
      if (s.relabel && info.diverged) {
        s.hindsight[idx].clear();  // states past a divergence teach nothing
      } else if (s.relabel) {
        s.relabelled +=
            s.hindsight[idx].flush(*s.relabel, s.options.hindsight_goals, terminated[idx] != 0,
                                   static_cast<float>(s.options.gamma),
                                   [&sink](const actors::NStepTransition& t) { sink.add(t); });
      }
      finish_episode(i, sink);
    }
  }
  s.advance_curriculum();
}

void Collector::step_held(const ActFunction& act, TransitionSink& sink) {
  Impl& s = *impl_;
  const int n = s.pool.size();
  const int act_dim = s.pool.action_size();
  const int interval = s.options.decision_interval;
  const auto& obs = s.pool.observations();
  bool any_decides = false;
  for (int i = 0; i < n; ++i)
    any_decides = any_decides || s.hold_steps[static_cast<std::size_t>(i)] == 0;
  const bool random = s.env_steps < s.options.random_steps;
  if (any_decides && !random) act(obs, s.actions);  // decisions for every row; deciding rows kept
  for (int i = 0; i < n; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    if (s.hold_steps[idx] != 0) continue;
    s.decision_obs.row(i) = obs.row(i);
    if (random) {
      for (int k = 0; k < act_dim; ++k)
        s.decisions(i, k) = static_cast<float>(s.random_rng.uniform(-1.0, 1.0));
    } else {
      s.add_noise(i, s.actions.row(i).data(), s.decisions.row(i).data());
    }
    s.hold_reward[idx] = 0.0;
  }
  // The control step: the held decisions, damped by the current rates.
  s.actions = s.decisions;
  if (!s.feedback_gain.empty()) {
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < act_dim; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        s.actions(i, k) = std::clamp(
            s.actions(i, k) - s.feedback_gain[kk] * obs(i, s.feedback_index[kk]), -1.0f, 1.0f);
      }
    }
  }
  s.pool.step(s.actions);
  s.env_steps += n;

  const auto& final_obs = s.pool.final_observations();
  const auto& rewards = s.pool.rewards();
  const auto& terminated = s.pool.terminated();
  const auto& truncated = s.pool.truncated();
  for (int i = 0; i < n; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    s.returns[idx] += rewards[i];
    s.hold_reward[idx] += rewards[i];
    const bool episode_ends = terminated[idx] || truncated[idx];
    if (++s.hold_steps[idx] == interval || episode_ends) {
      s.nstep[idx].push(
          s.decision_obs.row(i).data(), s.decisions.row(i).data(),
          static_cast<float>(s.hold_reward[idx] / s.hold_steps[idx]), final_obs.row(i).data(),
          terminated[idx] != 0, truncated[idx] != 0,
          [&sink](const actors::NStepTransition& t) { sink.add(t); }, s.hold_steps[idx]);
      s.hold_steps[idx] = 0;
    }
    if (episode_ends) finish_episode(i, sink);
  }
  s.advance_curriculum();
}

void Collector::finish_episode(int i, TransitionSink& sink) {
  Impl& s = *impl_;
  const auto idx = static_cast<std::size_t>(i);
  const envs::StepInfo& info = s.pool.infos()[idx];
  EpisodeSummary summary;
  summary.env = i;
  summary.episode = s.pool.episodes_done(i) - 1;
  summary.episode_return = s.returns[idx];
  summary.length = info.step;
  summary.success = info.terms.success;
  summary.capture_avoid = info.success_and_avoid;
  summary.min_d = info.min_d;
  summary.min_theta = info.min_theta;
  summary.final_d = info.terms.d;
  summary.diverged = info.diverged;
  sink.episode_end(summary);
  s.returns[idx] = 0.0;
  s.noise[idx]->reset();
  ++s.episodes;
  if (info.diverged) ++s.diverged_episodes;
  s.curriculum.episode_end(i, info.terms.success);
}

}  // namespace freefloat::actors
