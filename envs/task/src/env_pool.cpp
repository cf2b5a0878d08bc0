#include "freefloat/envs/env_pool.hpp"

#include "freefloat/common/random.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

namespace freefloat::envs {

struct EnvPool::Impl {
  enum class Op { kReset, kStep };

  std::vector<Env> envs;
  std::vector<std::uint64_t> env_seeds;
  std::vector<std::int64_t> episodes;  // index of the running episode per env
  RowMatrixXf obs;
  RowMatrixXf final_obs;
  Eigen::VectorXf rewards;
  std::vector<std::uint8_t> terminated;
  std::vector<std::uint8_t> truncated;
  std::vector<StepInfo> infos;
  std::vector<StepInfo> reset_infos;  // scratch for auto-resets
  int thread_count = 1;
  std::vector<int> slice_begin;  // slice t = [slice_begin[t], slice_begin[t+1])

  // Persistent workers (thread t >= 1 runs slice t; the caller runs slice 0).
  std::vector<std::thread> workers;
  std::mutex mutex;
  std::condition_variable start_cv;
  std::condition_variable done_cv;
  std::uint64_t generation = 0;
  int remaining = 0;
  bool stopping = false;
  Op op = Op::kStep;
  const Eigen::Ref<const RowMatrixXf>* actions = nullptr;
  std::vector<std::exception_ptr> errors;  // one per slice

  std::uint64_t episode_seed(int i) const {
    return common::derive_seed(env_seeds[static_cast<std::size_t>(i)],
                               static_cast<std::uint64_t>(episodes[static_cast<std::size_t>(i)]));
  }

  void run_slice(int t) {
    const auto ti = static_cast<std::size_t>(t);
    try {
      for (int i = slice_begin[ti]; i < slice_begin[ti + 1]; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        Env& env = envs[ui];
        if (op == Op::kReset) {
          episodes[ui] = 0;
          env.reset(episode_seed(i), obs.row(i).transpose(), infos[ui]);
          final_obs.row(i) = obs.row(i);
          rewards[i] = 0.0f;
          terminated[ui] = 0;
          truncated[ui] = 0;
          continue;
        }
        StepInfo& info = infos[ui];
        env.step(actions->row(i).transpose(), final_obs.row(i).transpose(), info);
        rewards[i] = static_cast<float>(info.reward);
        terminated[ui] = info.terminated ? 1 : 0;
        truncated[ui] = info.truncated ? 1 : 0;
        if (info.terminated || info.truncated) {
          ++episodes[ui];
          env.reset(episode_seed(i), obs.row(i).transpose(), reset_infos[ui]);
        } else {
          obs.row(i) = final_obs.row(i);
        }
      }
    } catch (...) {
      errors[ti] = std::current_exception();
    }
  }

  void worker_loop(int t) {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock lock(mutex);
        start_cv.wait(lock, [&] { return stopping || generation != seen; });
        if (stopping) return;
        seen = generation;
      }
      run_slice(t);
      {
        std::lock_guard lock(mutex);
        if (--remaining == 0) done_cv.notify_one();
      }
    }
  }

  void run(Op what) {
    op = what;
    std::fill(errors.begin(), errors.end(), nullptr);
    if (thread_count > 1) {
      {
        std::lock_guard lock(mutex);
        remaining = thread_count - 1;
        ++generation;
      }
      start_cv.notify_all();
    }
    run_slice(0);
    if (thread_count > 1) {
      std::unique_lock lock(mutex);
      done_cv.wait(lock, [&] { return remaining == 0; });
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
  const int obs_size = m.envs.front().observation_size();
  m.obs = RowMatrixXf::Zero(n, obs_size);
  m.final_obs = RowMatrixXf::Zero(n, obs_size);
  m.rewards = Eigen::VectorXf::Zero(n);
  m.terminated.assign(static_cast<std::size_t>(n), 0);
  m.truncated.assign(static_cast<std::size_t>(n), 0);
  m.infos.resize(static_cast<std::size_t>(n));
  m.reset_infos.resize(static_cast<std::size_t>(n));
  m.thread_count = std::min(options.threads, n);
  m.errors.resize(static_cast<std::size_t>(m.thread_count));
  for (int t = 0; t <= m.thread_count; ++t) {
    m.slice_begin.push_back(static_cast<int>(static_cast<long>(n) * t / m.thread_count));
  }
  for (int t = 1; t < m.thread_count; ++t) {
    m.workers.emplace_back([this, t] { impl_->worker_loop(t); });
  }
}

EnvPool::~EnvPool() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->start_cv.notify_all();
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
const Env& EnvPool::env(int i) const { return impl_->envs.at(static_cast<std::size_t>(i)); }

}  // namespace freefloat::envs
