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

  // Persistent workers: threads - 1 of them plus the calling thread claim
  // the envs of each call one by one from `work` = (generation << 32 | next
  // env), by compare-and-swap, so a claim of a stale generation fails. The
  // caller counts finished envs in `done` and returns when all n are, so a
  // worker that wakes late costs nothing (the caller ran its envs), and a
  // slow env (one that needs many adaptive substeps) does not hold up a
  // fixed slice. Each env's result depends on nothing but that env: results
  // are the same whichever thread ran it. The former mutex + condition
  // variable hand-off put a futex wake-up of the worker on every step's
  // critical path and gave 1.2x on 2 cores.
  std::vector<std::thread> workers;
  std::atomic<std::uint64_t> work{0};
  std::atomic<int> wake{0};  // bumped with each generation; workers block on it
  std::atomic<int> done{0};
  std::atomic<bool> stopping{false};
  std::uint32_t gen = 0;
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

  // Runs envs of generation g until none is left to claim.
  void drain(std::uint32_t g) {
    const auto n = static_cast<std::uint64_t>(envs.size());
    std::uint64_t w = work.load(std::memory_order_acquire);
    for (;;) {
      if ((w >> 32) != g || (w & 0xffffffffu) >= n) return;
      if (!work.compare_exchange_weak(w, w + 1, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
        continue;
      }
      run_env(static_cast<int>(w & 0xffffffffu));
      if (done.fetch_add(1, std::memory_order_acq_rel) + 1 == static_cast<int>(n)) {
        done.notify_one();
      }
      w = work.load(std::memory_order_acquire);
    }
  }

  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }

  // Brief spin (a control step is 20-100 µs; on a busy host spinning longer
  // only steals the core the other threads need), then block.
  static constexpr int kSpins = 256;
  template <typename Done>
  static void spin_then_wait(const std::atomic<int>& value, int old, Done&& finished) {
    for (int k = 0; k < kSpins; ++k) {
      if (finished()) return;
      pause();
    }
    while (!finished()) value.wait(old, std::memory_order_acquire), old = value.load();
  }

  void worker_loop() {
    int seen = 0;
    for (;;) {
      spin_then_wait(wake, seen, [&] { return wake.load(std::memory_order_acquire) != seen; });
      seen = wake.load(std::memory_order_acquire);
      if (stopping.load(std::memory_order_acquire)) return;
      drain(static_cast<std::uint32_t>(work.load(std::memory_order_acquire) >> 32));
    }
  }

  void run(Op what) {
    op = what;
    std::fill(errors.begin(), errors.end(), nullptr);
    done.store(0, std::memory_order_relaxed);
    ++gen;
    work.store(static_cast<std::uint64_t>(gen) << 32, std::memory_order_release);
    if (!workers.empty()) {
      wake.fetch_add(1, std::memory_order_release);
      wake.notify_all();
    }
    drain(gen);
    const int n = static_cast<int>(envs.size());
    for (int d = done.load(std::memory_order_acquire); d != n;
         d = done.load(std::memory_order_acquire)) {
      spin_then_wait(done, d, [&] { return done.load(std::memory_order_acquire) != d; });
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
  impl_->wake.fetch_add(1, std::memory_order_release);
  impl_->wake.notify_all();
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

void EnvPool::set_curriculum_level(double level) {
  for (Env& e : impl_->envs) e.set_curriculum_level(level);
}

}  // namespace freefloat::envs
