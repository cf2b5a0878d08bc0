// Experience replay: a fixed-capacity ring buffer of transitions in
// pre-allocated float arrays, sampled uniformly or (option) in proportion to
// priorities (Schaul et al. 2016, proportional variant, sum-tree).
//
// A transition is (s, a, r, s', discount). `discount` is the factor that
// multiplies the bootstrapped value of s' in the target:
//   y = r + discount * Q'(s', mu'(s')),
// so 0 marks a terminal s' (y = r, spec §6 and Table 4.1), and gamma^n marks a
// non-terminal s' n steps ahead -- including a time-limit truncation, which is
// not a terminal state and is bootstrapped through (NStepAccumulator makes
// these). Memory: capacity * (2*obs + act + 2) floats, all allocated at
// construction; inserting and sampling never allocate.
#pragma once

#include <freefloat/common/random.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace freefloat::learner {

// A sampled minibatch, one sample per column; allocated once by the learner.
struct Batch {
  Batch() = default;
  Batch(int obs_dim, int act_dim, int size);
  int size() const { return static_cast<int>(reward.size()); }
  Eigen::MatrixXf obs;              // obs_dim x size
  Eigen::MatrixXf action;           // act_dim x size
  Eigen::VectorXf reward;           // size
  Eigen::MatrixXf next_obs;         // obs_dim x size
  Eigen::VectorXf discount;         // size; 0 = terminal
  Eigen::VectorXf weight;           // importance weight (1 for uniform sampling)
  std::vector<std::int64_t> index;  // buffer slot of each sample (for priority updates)
};

struct ReplayOptions {
  std::int64_t capacity = 50000;   // spec §6: replay 50 000 (larger allowed)
  bool prioritized = false;        // proportional prioritised replay
  double alpha = 0.6;              // priority exponent, p = (|td| + eps)^alpha (Schaul et al.)
  double beta = 0.4;               // importance-weight exponent, set per update (anneal to 1)
  double priority_epsilon = 1e-6;  // keeps every transition sampleable
};

// The buffer's contents for checkpoints: the first `size` slots of each
// array (slot-major, as stored), the ring position and, when prioritised,
// the sum tree.
struct ReplayState {
  std::int64_t size = 0, next = 0, inserted = 0;
  std::vector<float> obs, action, next_obs, reward, discount;
  std::vector<double> tree;  // empty unless prioritised
  double max_priority = 1.0;
};

class ReplayBuffer {
 public:
  // Throws std::invalid_argument for non-positive sizes or out-of-range options.
  ReplayBuffer(int obs_dim, int act_dim, ReplayOptions options);

  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  std::int64_t capacity() const { return capacity_; }
  std::int64_t size() const { return size_; }
  std::int64_t inserted() const { return inserted_; }  // total ever added
  const ReplayOptions& options() const { return options_; }

  // Copies one transition in, overwriting the oldest when full. New
  // transitions get the largest priority seen so far (sampled soon, Schaul
  // et al.). Throws std::invalid_argument on a non-finite value (naming which).
  void add(const float* obs, const float* action, float reward, const float* next_obs,
           float discount);

  // Fills `out` (its size() samples) with replacement. Uniform: every stored
  // transition equally likely. Prioritised: stratified over the priority
  // mass, weight = (N * P(i))^-beta normalised by the batch maximum.
  // Throws std::logic_error when empty.
  void sample(common::Rng& rng, Batch& out) const;

  // Sets priorities of sampled slots from their TD errors (prioritised only).
  void update_priorities(const std::vector<std::int64_t>& index, const float* td_error, int n);

  // Probability that one draw picks `slot` (for tests and diagnostics).
  double probability(std::int64_t slot) const;

  void set_beta(double beta) { options_.beta = beta; }

  ReplayState save_state() const;
  // Throws std::invalid_argument (naming the part) if the state does not fit
  // this buffer's dims, capacity and prioritisation; the buffer is unchanged then.
  void restore_state(const ReplayState& state);

 private:
  void set_priority(std::int64_t slot, double priority);
  std::int64_t find_prefix(double mass) const;

  int obs_dim_;
  int act_dim_;
  std::int64_t capacity_;
  ReplayOptions options_;
  std::vector<float> obs_, act_, next_obs_, reward_, discount_;
  std::int64_t size_ = 0;
  std::int64_t next_ = 0;
  std::int64_t inserted_ = 0;
  // Sum tree over priorities^alpha: leaves at [leaves_, 2*leaves_), node i = sum of children.
  std::int64_t leaves_ = 0;
  std::vector<double> tree_;
  double max_priority_ = 1.0;
};

}  // namespace freefloat::learner
