#include "freefloat/envs/env_pool.hpp"

#include "freefloat/common/random.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>
#include <thread>

namespace freefloat::envs {

struct EnvPool::Impl {
  enum class Op { kReset, kStep };

  std::vector<Env> envs;
  std::vector<std::uint64_t> env_seeds;
  std::vector<std::int64_t> episodes;  // index of the running episode per env
  std::vector<std::int64_t> diverged;  // per env, so that workers never share a counter
  RowMatrixXf obs;
  RowMatrixXf final_obs;
  Eigen::VectorXf rewards;
  std::vector<std::uint8_t> terminated;
  std::vector<std::uint8_t> truncated;
  std::vector<StepInfo> infos;
  std::vector<StepInfo> reset_infos;  // scratch for auto-resets
  int thread_count = 1;

  // Persistent workers: threads - 1 of them plus the calling thread share the
  // envs of each call through an atomic cursor (env by env, so a slow env,
  // e.g. one whose wrist spins and needs many substeps, does not hold up a
  // fixed slice). Each env's result depends on nothing but that env, so the
  // results are the same whichever thread runs it. Hand-off: the caller bumps
  // `generation`; waiting threads spin briefly (a control step is ~20-100
  // µs, a futex wake-up on this VM costs about as much) and then block in
  // atomic wait. session 1's mutex + condition variable hand-off paid a
  // wake-up per step and gave 1.2x on 2 cores.
  std::vector<std::thread> workers;
  std::atomic<int> generation{0};
  std::atomic<int> next_env{0};
  std::atomic<int> busy{0};  // threads still working on this generation
  std::atomic<bool> stopping{false};
  Op op = Op::kStep;
  const Eigen::Ref<const RowMatrixXf>* actions = nullptr;
  std::vector<std::exception_ptr> errors;  // one per env (no sharing between threads)

  std::uint64_t episode_seed(int i) const {
    return common::derive_seed(env_seeds[static_cast<std::size_t>(i)],
                               static_cast<std::uint64_t>(episodes[static_cast<std::size_t>(i)]));
  }

  void run_env(int i) {
    const auto ui = static_cast<std::size_t>(i);
    try {
      Env& env = envs[ui];
      if (op == Op::kReset) {
        episodes[ui] = 0;
        env.reset(episode_seed(i), obs.row(i).transpose(), infos[ui]);
        final_obs.row(i) = obs.row(i);
        rewards[i] = 0.0f;
        terminated[ui] = 0;
        truncated[ui] = 0;
        return;
      }
      StepInfo& info = infos[ui];
      env.step(actions->row(i).transpose(), final_obs.row(i).transpose(), info);
      rewards[i] = static_cast<float>(info.reward);
      terminated[ui] = info.terminated ? 1 : 0;
      truncated[ui] = info.truncated ? 1 : 0;
      if (info.terminated || info.truncated) {
        ++episodes[ui];
        if (info.diverged) ++diverged[ui];
        env.reset(episode_seed(i), obs.row(i).transpose(), reset_infos[ui]);
      } else {
        obs.row(i) = final_obs.row(i);
      }
    } catch (...) {
      errors[ui] = std::current_exception();
    }
  }

  void drain() {
    const int n = static_cast<int>(envs.size());
    for (int i = next_env.fetch_add(1, std::memory_order_relaxed); i < n;
         i = next_env.fetch_add(1, std::memory_order_relaxed)) {
      run_env(i);
    }
  }

  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }

  // Spins up to kSpins rounds for `value` to leave `old`, then blocks.
  static constexpr int kSpins = 4000;  // ~50-100 µs of pause instructions
  template <typename T>
  static void wait_while_equal(const std::atomic<T>& value, T old) {
    for (int k = 0; k < kSpins; ++k) {
      if (value.load(std::memory_order_acquire) != old) return;
      pause();
    }
    while (value.load(std::memory_order_acquire) == old) value.wait(old, std::memory_order_acquire);
  }

  void worker_loop() {
    int seen = 0;
    for (;;) {
      wait_while_equal(generation, seen);
      if (stopping.load(std::memory_order_acquire)) return;
      seen = generation.load(std::memory_order_acquire);
      drain();
      if (busy.fetch_sub(1, std::memory_order_acq_rel) == 1) busy.notify_one();
    }
  }

  void run(Op what) {
    op = what;
    std::fill(errors.begin(), errors.end(), nullptr);
    next_env.store(0, std::memory_order_relaxed);
    const int helpers = static_cast<int>(workers.size());
    if (helpers > 0) {
      busy.store(helpers, std::memory_order_relaxed);
      generation.fetch_add(1, std::memory_order_release);
      generation.notify_all();
    }
    drain();
    if (helpers > 0) {
      for (int b = busy.load(std::memory_order_acquire); b != 0;
           b = busy.load(std::memory_order_acquire)) {
        wait_while_equal(busy, b);
      }
    }
    for (auto& e : errors) {
      if (e) std::rethrow_exception(e);
    }
  }
};

EnvPool::EnvPool(const ScenarioConfig& scenario, const EnvPoolOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (options.num_envs < 1) {
    throw std::invalid_argument("EnvPool: num_envs = " + std::to_string(options.num_envs) +
                                ", need >= 1");
  }
  if (options.threads < 1) {
    throw std::invalid_argument("EnvPool: threads = " + std::to_string(options.threads) +
                                ", need >= 1");
  }
  Impl& m = *impl_;
  const int n = options.num_envs;
  m.envs.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    m.envs.emplace_back(scenario);
    m.env_seeds.push_back(common::derive_seed(options.seed, static_cast<std::uint64_t>(i)));
  }
  m.episodes.assign(static_cast<std::size_t>(n), 0);
  m.diverged.assign(static_cast<std::size_t>(n), 0);
  const int obs_size = m.envs.front().observation_size();
  m.obs = RowMatrixXf::Zero(n, obs_size);
  m.final_obs = RowMatrixXf::Zero(n, obs_size);
  m.rewards = Eigen::VectorXf::Zero(n);
  m.terminated.assign(static_cast<std::size_t>(n), 0);
  m.truncated.assign(static_cast<std::size_t>(n), 0);
  m.infos.resize(static_cast<std::size_t>(n));
  m.reset_infos.resize(static_cast<std::size_t>(n));
  m.thread_count = std::min(options.threads, n);
  m.errors.resize(static_cast<std::size_t>(n));
  for (int t = 1; t < m.thread_count; ++t) {
    m.workers.emplace_back([this] { impl_->worker_loop(); });
  }
}

EnvPool::~EnvPool() {
  impl_->stopping.store(true, std::memory_order_release);
  impl_->generation.fetch_add(1, std::memory_order_release);
  impl_->generation.notify_all();
  for (auto& w : impl_->workers) w.join();
}

int EnvPool::size() const { return static_cast<int>(impl_->envs.size()); }
int EnvPool::threads() const { return impl_->thread_count; }
int EnvPool::observation_size() const { return impl_->envs.front().observation_size(); }
int EnvPool::action_size() const { return impl_->envs.front().action_size(); }
const ObservationLayout& EnvPool::observation_layout() const {
  return impl_->envs.front().observation_layout();
}

void EnvPool::reset() { impl_->run(Impl::Op::kReset); }

void EnvPool::step(const Eigen::Ref<const RowMatrixXf>& actions) {
  if (actions.rows() != size() || actions.cols() != action_size()) {
    throw std::invalid_argument("EnvPool::step: actions are " + std::to_string(actions.rows()) +
                                " x " + std::to_string(actions.cols()) + ", need " +
                                std::to_string(size()) + " x " + std::to_string(action_size()) +
                                " (one row per env)");
  }
  for (Eigen::Index r = 0; r < actions.rows(); ++r) {
    for (Eigen::Index c = 0; c < actions.cols(); ++c) {
      if (std::isnan(actions(r, c))) {
        throw std::invalid_argument("EnvPool::step: action of env " + std::to_string(r) +
                                    ", joint " + std::to_string(c + 1) + " is NaN");
      }
    }
  }
  impl_->actions = &actions;
  impl_->run(Impl::Op::kStep);
  impl_->actions = nullptr;
}

const RowMatrixXf& EnvPool::observations() const { return impl_->obs; }
const RowMatrixXf& EnvPool::final_observations() const { return impl_->final_obs; }
const Eigen::VectorXf& EnvPool::rewards() const { return impl_->rewards; }
const std::vector<std::uint8_t>& EnvPool::terminated() const { return impl_->terminated; }
const std::vector<std::uint8_t>& EnvPool::truncated() const { return impl_->truncated; }
const std::vector<StepInfo>& EnvPool::infos() const { return impl_->infos; }
std::int64_t EnvPool::episodes_done(int env) const {
  return impl_->episodes.at(static_cast<std::size_t>(env));
}
std::int64_t EnvPool::diverged_episodes() const {
  std::int64_t total = 0;
  for (const std::int64_t d : impl_->diverged) total += d;
  return total;
}
const Env& EnvPool::env(int i) const { return impl_->envs.at(static_cast<std::size_t>(i)); }

}  // namespace freefloat::envs
