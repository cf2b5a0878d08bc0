// n-step returns for one environment's stream of transitions.
//
// Feed it every step in order; it emits replay transitions
//   (s_t, a_t, R = sum_{k<m} gamma^k r_{t+k}, s_{t+m}, discount)
// with m = n normally. Termination at step t+k < t+n cuts the sum there and
// gives discount 0 (y = R, no bootstrap). Truncation (time limit) also ends
// the episode, but s_{t+m} is a real, non-terminal state: discount = gamma^m
// and the target bootstraps from it. At either end every pending step is
// flushed with its shortened horizon, so no step of an episode is lost.
// n = 1 gives the plain one-step transitions of Table 4.1.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace freefloat::actors {

struct NStepTransition {
  const float* obs;
  const float* action;
  float reward;
  const float* next_obs;
  float discount;
  // A hindsight-relabelled copy of a real step (envs/hindsight.hpp): it goes
  // into the replay but is not an env step of its own (counts, rate limits).
  bool relabelled = false;
  // Control steps the transition's first step stands for: 1, or up to the
  // decision interval for a held decision (actors/collector.hpp); 0 for a
  // relabelled copy. What the learner's rate limiter counts.
  int env_steps = 1;
};

class NStepAccumulator {
 public:
  // Throws std::invalid_argument unless n >= 1 and 0 <= gamma <= 1.
  NStepAccumulator(int obs_dim, int act_dim, int n, double gamma);

  // One environment step (or one held decision of `env_steps` control
  // steps). `emit` is called for each finished transition (zero, one, or
  // after an episode end up to n); the pointers it gets are valid only
  // during the call.
  template <typename Emit>
  void push(const float* obs, const float* action, float reward, const float* next_obs,
            bool terminated, bool truncated, Emit&& emit, int env_steps = 1) {
    store(obs, action, reward);
    steps_[static_cast<std::size_t>(slot(count_ - 1))] = env_steps;
    if (terminated || truncated) {
      while (count_ > 0) emit_front(next_obs, terminated, emit);
    } else if (count_ == n_) {
      emit_front(next_obs, false, emit);
    }
  }

  int pending() const { return count_; }
  void clear() { count_ = 0; }

 private:
  void store(const float* obs, const float* action, float reward);
  template <typename Emit>
  void emit_front(const float* next_obs, bool terminal, Emit& emit) {
    double ret = 0.0, g = 1.0;
    for (int k = 0; k < count_; ++k) {
      ret += g * rewards_[static_cast<std::size_t>(slot(k))];
      g *= gamma_;
    }
    const int s = slot(0);
    NStepTransition t{obs_.data() + static_cast<std::ptrdiff_t>(s) * obs_dim_,
                      act_.data() + static_cast<std::ptrdiff_t>(s) * act_dim_,
                      static_cast<float>(ret),
                      next_obs,
                      terminal ? 0.0f : static_cast<float>(g),
                      false,
                      steps_[static_cast<std::size_t>(s)]};
    emit(t);
    head_ = (head_ + 1) % n_;
    --count_;
  }
  int slot(int k) const { return (head_ + k) % n_; }

  int obs_dim_, act_dim_, n_;
  double gamma_;
  std::vector<float> obs_, act_;
  std::vector<double> rewards_;
  std::vector<int> steps_;  // env steps per stored step
  int head_ = 0;
  int count_ = 0;
};

}  // namespace freefloat::actors
