#include "freefloat/learner/rate_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::learner {
namespace {

std::string num(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

}  // namespace

RateLimiter::RateLimiter(const RateLimiterOptions& o) : options_(o) {
  if (!(o.updates_per_insert > 0.0) || !std::isfinite(o.updates_per_insert)) {
    throw std::invalid_argument("rate limiter: updates_per_insert = " + num(o.updates_per_insert) +
                                ", must be a finite number > 0");
  }
  if (o.min_size_to_update < 1) {
    throw std::invalid_argument("rate limiter: min_size_to_update = " +
                                std::to_string(o.min_size_to_update) + ", must be >= 1");
  }
  const double min_buffer = std::max(1.0, o.updates_per_insert);
  if (!(o.error_buffer >= min_buffer) || !std::isfinite(o.error_buffer)) {
    throw std::invalid_argument("rate limiter: error_buffer = " + num(o.error_buffer) +
                                ", must be >= max(1, updates_per_insert) = " + num(min_buffer) +
                                " (a smaller buffer can block inserts and updates at once)");
  }
  const double offset = static_cast<double>(o.min_size_to_update) * o.updates_per_insert;
  lo_ = offset - o.error_buffer;
  hi_ = offset + o.error_buffer;
}

bool RateLimiter::insert_allowed_locked() const {
  return static_cast<double>(counts_.inserts + 1) * options_.updates_per_insert -
             static_cast<double>(counts_.updates) <=
         hi_;
}

bool RateLimiter::update_allowed_locked() const {
  return counts_.inserts >= options_.min_size_to_update &&
         static_cast<double>(counts_.inserts) * options_.updates_per_insert -
                 static_cast<double>(counts_.updates) - 1.0 >=
             lo_;
}

template <class Pred>
bool RateLimiter::wait(std::unique_lock<std::mutex>& lock, std::chrono::nanoseconds timeout,
                       Pred allowed) {
  auto ready = [&] { return closed_ || allowed(); };
  // wait_for(max) would overflow the clock arithmetic; a year is "forever".
  if (timeout >= std::chrono::hours(24 * 365)) {
    changed_.wait(lock, ready);
  } else if (!changed_.wait_for(lock, timeout, ready)) {
    return false;
  }
  return !closed_;
}

bool RateLimiter::try_insert(std::int64_t n) {
  if (n < 0) throw std::invalid_argument("rate limiter: insert of " + std::to_string(n) + " < 0");
  {
    std::lock_guard lock(mutex_);
    if (closed_ || !insert_allowed_locked()) return false;
    counts_.inserts += n;
  }
  changed_.notify_all();
  return true;
}

bool RateLimiter::try_update() {
  {
    std::lock_guard lock(mutex_);
    if (closed_ || !update_allowed_locked()) return false;
    ++counts_.updates;
  }
  changed_.notify_all();
  return true;
}

bool RateLimiter::insert(std::int64_t n, std::chrono::nanoseconds timeout) {
  if (n < 0) throw std::invalid_argument("rate limiter: insert of " + std::to_string(n) + " < 0");
  {
    std::unique_lock lock(mutex_);
    if (!wait(lock, timeout, [this] { return insert_allowed_locked(); })) return false;
    counts_.inserts += n;
  }
  changed_.notify_all();
  return true;
}

bool RateLimiter::update(std::chrono::nanoseconds timeout) {
  {
    std::unique_lock lock(mutex_);
    if (!wait(lock, timeout, [this] { return update_allowed_locked(); })) return false;
    ++counts_.updates;
  }
  changed_.notify_all();
  return true;
}

bool RateLimiter::can_insert() const {
  std::lock_guard lock(mutex_);
  return !closed_ && insert_allowed_locked();
}

bool RateLimiter::can_update() const {
  std::lock_guard lock(mutex_);
  return !closed_ && update_allowed_locked();
}

std::int64_t RateLimiter::updates_available() const {
  std::lock_guard lock(mutex_);
  if (closed_ || counts_.inserts < options_.min_size_to_update) return 0;
  // Largest k with I*r - (U + k) >= lo, i.e. k <= I*r - U - lo.
  const double k = std::floor(static_cast<double>(counts_.inserts) * options_.updates_per_insert -
                              static_cast<double>(counts_.updates) - lo_);
  return k > 0 ? static_cast<std::int64_t>(k) : 0;
}

void RateLimiter::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

bool RateLimiter::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

RateLimiter::Counts RateLimiter::counts() const {
  std::lock_guard lock(mutex_);
  return counts_;
}

void RateLimiter::restore(const Counts& counts) {
  if (counts.inserts < 0 || counts.updates < 0) {
    throw std::invalid_argument("rate limiter: restored counts must be >= 0 (inserts " +
                                std::to_string(counts.inserts) + ", updates " +
                                std::to_string(counts.updates) + ")");
  }
  {
    std::lock_guard lock(mutex_);
    counts_ = counts;
  }
  changed_.notify_all();
}

}  // namespace freefloat::learner
