#include "freefloat/learner/normalizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::learner {

RunningNormalizer::RunningNormalizer(int dim, double clip, double min_stddev, double window)
    : mean_(Eigen::VectorXd::Zero(dim > 0 ? dim : 0)),
      m2_(Eigen::VectorXd::Zero(dim > 0 ? dim : 0)),
      clip_(clip),
      min_stddev_(min_stddev),
      window_(window),
      scale_cache_(Eigen::VectorXf::Ones(dim > 0 ? dim : 0)),
      mean_cache_(Eigen::VectorXf::Zero(dim > 0 ? dim : 0)) {
  if (dim <= 0 || !(clip > 0) || !(min_stddev > 0) || !(window == 0 || window >= 2)) {
    throw std::invalid_argument(
        "RunningNormalizer: need dim >= 1, clip > 0, min_stddev > 0, window 0 or >= 2; got " +
        std::to_string(dim) + ", " + std::to_string(clip) + ", " + std::to_string(min_stddev) +
        ", " + std::to_string(window));
  }
}

Eigen::VectorXd RunningNormalizer::variance() const {
  if (count_ < 2) return Eigen::VectorXd::Zero(dim());
  return m2_ / count_;
}

void RunningNormalizer::merge_moments(double n_b, const Eigen::VectorXd& mean_b,
                                      const Eigen::VectorXd& m2_b) {
  if (n_b <= 0) return;
  const double n = count_ + n_b;
  const Eigen::VectorXd delta = mean_b - mean_;
  mean_ += delta * (n_b / n);
  m2_ += m2_b + delta.cwiseProduct(delta) * (count_ * n_b / n);
  count_ = n;
  forget_beyond_window();
  refresh_cache();
}

void RunningNormalizer::restore(double count, const Eigen::VectorXd& mean,
                                const Eigen::VectorXd& m2) {
  if (mean.size() != mean_.size() || m2.size() != m2_.size() || !(count >= 0) ||
      !std::isfinite(count) || !mean.allFinite() || !m2.allFinite() || (m2.array() < 0).any()) {
    throw std::invalid_argument("RunningNormalizer::restore: expected count >= 0 and " +
                                std::to_string(dim()) + " finite means / non-negative M2, got " +
                                std::to_string(mean.size()) + " / " + std::to_string(m2.size()) +
                                " values, count " + std::to_string(count));
  }
  count_ = count;
  mean_ = mean;
  m2_ = m2;
  refresh_cache();
}

void RunningNormalizer::forget_beyond_window() {
  if (window_ > 0 && count_ > window_) {
    m2_ *= window_ / count_;  // same variance, fewer samples behind it
    count_ = window_;
  }
}

void RunningNormalizer::refresh_cache() {
  for (int i = 0; i < dim(); ++i) {
    // Until two samples exist there is no spread to divide by: pass through centred.
    const double sd = count_ >= 2 ? std::max(std::sqrt(m2_[i] / count_), min_stddev_) : 1.0;
    scale_cache_[i] = static_cast<float>(1.0 / sd);
    mean_cache_[i] = static_cast<float>(mean_[i]);
  }
}

void RunningNormalizer::update(const Eigen::Ref<const Eigen::MatrixXf>& batch) {
  if (batch.rows() != dim()) {
    throw std::invalid_argument("RunningNormalizer::update: batch has " +
                                std::to_string(batch.rows()) + " rows, expected " +
                                std::to_string(dim()));
  }
  if (batch.cols() == 0) return;
  if (!batch.allFinite()) {
    throw std::invalid_argument("RunningNormalizer::update: batch contains a non-finite value");
  }
  // Welford, one sample at a time: no temporaries, so ingest never allocates.
  for (Eigen::Index j = 0; j < batch.cols(); ++j) {
    count_ += 1.0;
    for (int i = 0; i < dim(); ++i) {
      const double x = batch(i, j);
      const double d = x - mean_[i];
      mean_[i] += d / count_;
      m2_[i] += d * (x - mean_[i]);
    }
    forget_beyond_window();
  }
  refresh_cache();
}

void RunningNormalizer::merge(const RunningNormalizer& other) {
  if (other.dim() != dim()) {
    throw std::invalid_argument("RunningNormalizer::merge: dimensions differ (" +
                                std::to_string(other.dim()) + " vs " + std::to_string(dim()) + ")");
  }
  merge_moments(other.count_, other.mean_, other.m2_);
}

void RunningNormalizer::normalize(Eigen::Ref<Eigen::MatrixXf> x) const {
  const float c = static_cast<float>(clip_);
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    for (int i = 0; i < dim(); ++i) {
      x(i, j) = std::clamp((x(i, j) - mean_cache_[i]) * scale_cache_[i], -c, c);
    }
  }
}

policy::NormalizerState RunningNormalizer::export_state() const {
  policy::NormalizerState s;
  s.mean = mean_cache_;
  s.stddev = scale_cache_.cwiseInverse();
  s.clip = static_cast<float>(clip_);
  return s;
}

}  // namespace freefloat::learner
