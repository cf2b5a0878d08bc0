#include "freefloat/learner/replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace freefloat::learner {

Batch::Batch(int obs_dim, int act_dim, int size)
    : obs(Eigen::MatrixXf::Zero(obs_dim, size)),
      action(Eigen::MatrixXf::Zero(act_dim, size)),
      reward(Eigen::VectorXf::Zero(size)),
      next_obs(Eigen::MatrixXf::Zero(obs_dim, size)),
      discount(Eigen::VectorXf::Zero(size)),
      weight(Eigen::VectorXf::Ones(size)),
      index(static_cast<std::size_t>(size), 0) {}

ReplayBuffer::ReplayBuffer(int obs_dim, int act_dim, ReplayOptions options)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(options.capacity), options_(options) {
  if (obs_dim <= 0 || act_dim <= 0) {
    throw std::invalid_argument("ReplayBuffer: obs_dim and act_dim must be >= 1, got " +
                                std::to_string(obs_dim) + ", " + std::to_string(act_dim));
  }
  if (capacity_ < 1 || capacity_ > (std::int64_t{1} << 31)) {
    throw std::invalid_argument("ReplayBuffer: capacity must be in [1, 2^31], got " +
                                std::to_string(capacity_));
  }
  if (options.prioritized &&
      (!(options.alpha >= 0) || !(options.beta >= 0) || !(options.priority_epsilon > 0))) {
    throw std::invalid_argument(
        "ReplayBuffer: prioritised replay needs alpha >= 0, beta >= 0, priority_epsilon > 0");
  }
  const auto cap = static_cast<std::size_t>(capacity_);
  obs_.assign(cap * obs_dim, 0.0f);
  next_obs_.assign(cap * obs_dim, 0.0f);
  act_.assign(cap * act_dim, 0.0f);
  reward_.assign(cap, 0.0f);
  discount_.assign(cap, 0.0f);
  if (options.prioritized) {
    leaves_ = 1;
    while (leaves_ < capacity_) leaves_ *= 2;
    tree_.assign(static_cast<std::size_t>(2 * leaves_), 0.0);
  }
}

ReplayState ReplayBuffer::save_state() const {
  ReplayState s;
  s.size = size_;
  s.next = next_;
  s.inserted = inserted_;
  const auto n = static_cast<std::size_t>(size_);
  const auto od = static_cast<std::size_t>(obs_dim_), ad = static_cast<std::size_t>(act_dim_);
  s.obs.assign(obs_.begin(), obs_.begin() + static_cast<std::ptrdiff_t>(n * od));
  s.next_obs.assign(next_obs_.begin(), next_obs_.begin() + static_cast<std::ptrdiff_t>(n * od));
  s.action.assign(act_.begin(), act_.begin() + static_cast<std::ptrdiff_t>(n * ad));
  s.reward.assign(reward_.begin(), reward_.begin() + static_cast<std::ptrdiff_t>(n));
  s.discount.assign(discount_.begin(), discount_.begin() + static_cast<std::ptrdiff_t>(n));
  if (options_.prioritized) s.tree = tree_;
  s.max_priority = max_priority_;
  return s;
}

void ReplayBuffer::restore_state(const ReplayState& s) {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("replay state does not fit this buffer: " + what);
  };
  if (s.size < 0 || s.size > capacity_ || s.next < 0 || s.next >= capacity_ ||
      s.inserted < s.size || (s.size < capacity_ && s.next != s.size)) {
    fail("size " + std::to_string(s.size) + ", next " + std::to_string(s.next) + ", inserted " +
         std::to_string(s.inserted) + " with capacity " + std::to_string(capacity_));
  }
  const auto n = static_cast<std::size_t>(s.size);
  if (s.obs.size() != n * static_cast<std::size_t>(obs_dim_) || s.next_obs.size() != s.obs.size() ||
      s.action.size() != n * static_cast<std::size_t>(act_dim_) || s.reward.size() != n ||
      s.discount.size() != n) {
    fail("array lengths do not match " + std::to_string(n) + " transitions of obs " +
         std::to_string(obs_dim_) + ", actions " + std::to_string(act_dim_));
  }
  if (s.tree.size() != (options_.prioritized ? tree_.size() : 0u))
    fail("priority tree of " + std::to_string(s.tree.size()) + " nodes (prioritized replay is " +
         (options_.prioritized ? "on" : "off") + ")");
  if (!(s.max_priority > 0) || !std::isfinite(s.max_priority)) fail("max priority not > 0");
  std::copy(s.obs.begin(), s.obs.end(), obs_.begin());
  std::copy(s.next_obs.begin(), s.next_obs.end(), next_obs_.begin());
  std::copy(s.action.begin(), s.action.end(), act_.begin());
  std::copy(s.reward.begin(), s.reward.end(), reward_.begin());
  std::copy(s.discount.begin(), s.discount.end(), discount_.begin());
  if (options_.prioritized) tree_ = s.tree;
  size_ = s.size;
  next_ = s.next;
  inserted_ = s.inserted;
  max_priority_ = s.max_priority;
}

void ReplayBuffer::add(const float* obs, const float* action, float reward, const float* next_obs,
                       float discount) {
  auto check = [](const float* p, int n, const char* what) {
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(p[i])) {
        throw std::invalid_argument(std::string("ReplayBuffer::add: ") + what + "[" +
                                    std::to_string(i) + "] is not finite (" + std::to_string(p[i]) +
                                    ")");
      }
    }
  };
  check(obs, obs_dim_, "obs");
  check(action, act_dim_, "action");
  check(next_obs, obs_dim_, "next_obs");
  check(&reward, 1, "reward");
  if (!(discount >= 0.0f && discount <= 1.0f)) {
    throw std::invalid_argument("ReplayBuffer::add: discount must be in [0, 1], got " +
                                std::to_string(discount));
  }
  const std::int64_t s = next_;
  std::memcpy(obs_.data() + s * obs_dim_, obs, sizeof(float) * obs_dim_);
  std::memcpy(next_obs_.data() + s * obs_dim_, next_obs, sizeof(float) * obs_dim_);
  std::memcpy(act_.data() + s * act_dim_, action, sizeof(float) * act_dim_);
  reward_[static_cast<std::size_t>(s)] = reward;
  discount_[static_cast<std::size_t>(s)] = discount;
  if (options_.prioritized) set_priority(s, max_priority_);
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  ++inserted_;
}

void ReplayBuffer::set_priority(std::int64_t slot, double priority) {
  std::int64_t i = slot + leaves_;
  tree_[static_cast<std::size_t>(i)] = std::pow(priority, options_.alpha);
  for (i /= 2; i >= 1; i /= 2) {
    tree_[static_cast<std::size_t>(i)] =
        tree_[static_cast<std::size_t>(2 * i)] + tree_[static_cast<std::size_t>(2 * i + 1)];
  }
}

std::int64_t ReplayBuffer::find_prefix(double mass) const {
  std::int64_t i = 1;
  while (i < leaves_) {
    const double left = tree_[static_cast<std::size_t>(2 * i)];
    if (mass < left) {
      i = 2 * i;
    } else {
      mass -= left;
      i = 2 * i + 1;
    }
  }
  // Rounding can walk past the last filled leaf; clamp into the stored range.
  return std::min(i - leaves_, size_ - 1);
}

void ReplayBuffer::sample(common::Rng& rng, Batch& out) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  const int n = out.size();
  const double total = options_.prioritized ? tree_[1] : 0.0;
  double max_w = 0.0;
  for (int j = 0; j < n; ++j) {
    std::int64_t s;
    if (options_.prioritized) {
      // Stratified: one draw per equal slice of the priority mass.
      const double u = (j + rng.uniform()) * total / n;
      s = find_prefix(u);
      const double p = tree_[static_cast<std::size_t>(s + leaves_)] / total;
      const double w = std::pow(double(size_) * p, -options_.beta);
      out.weight[j] = static_cast<float>(w);
      max_w = std::max(max_w, w);
    } else {
      s = static_cast<std::int64_t>(rng.below(static_cast<std::uint64_t>(size_)));
      out.weight[j] = 1.0f;
    }
    out.index[static_cast<std::size_t>(j)] = s;
    std::memcpy(out.obs.col(j).data(), obs_.data() + s * obs_dim_, sizeof(float) * obs_dim_);
    std::memcpy(out.next_obs.col(j).data(), next_obs_.data() + s * obs_dim_,
                sizeof(float) * obs_dim_);
    std::memcpy(out.action.col(j).data(), act_.data() + s * act_dim_, sizeof(float) * act_dim_);
    out.reward[j] = reward_[static_cast<std::size_t>(s)];
    out.discount[j] = discount_[static_cast<std::size_t>(s)];
  }
  if (options_.prioritized && max_w > 0) out.weight /= static_cast<float>(max_w);
}

void ReplayBuffer::update_priorities(const std::vector<std::int64_t>& index, const float* td_error,
                                     int n) {
  if (!options_.prioritized) return;
  for (int j = 0; j < n; ++j) {
    const std::int64_t s = index[static_cast<std::size_t>(j)];
    if (s < 0 || s >= size_) {
      throw std::out_of_range("ReplayBuffer::update_priorities: slot " + std::to_string(s) +
                              " is outside the " + std::to_string(size_) + " stored");
    }
    const double p = std::abs(double(td_error[j])) + options_.priority_epsilon;
    if (!std::isfinite(p)) {
      throw std::invalid_argument("ReplayBuffer::update_priorities: TD error of slot " +
                                  std::to_string(s) + " is not finite");
    }
    max_priority_ = std::max(max_priority_, p);
    set_priority(s, p);
  }
}

double ReplayBuffer::probability(std::int64_t slot) const {
  if (slot < 0 || slot >= size_) return 0.0;
  if (!options_.prioritized) return 1.0 / double(size_);
  return tree_[static_cast<std::size_t>(slot + leaves_)] / tree_[1];
}

}  // namespace freefloat::learner
