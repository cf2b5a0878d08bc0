// Running observation statistics for training, frozen into a
// policy::NormalizerState for the snapshot: x_norm = clamp((x - mean) /
// stddev, -clip, clip). Counts, means and squared deviations are double and
// merged with Chan et al.'s parallel formula, so batches from many actors
// combine exactly as if seen one by one (up to rounding).
#pragma once

#include <freefloat/policy/network.hpp>

#include <Eigen/Core>

#include <cstdint>

namespace freefloat::learner {

class RunningNormalizer {
 public:
  // `min_stddev` keeps constant inputs (e.g. a fixed target) from dividing by 0.
  // `window` > 0 caps the count at that many samples, keeping mean and
  // variance, so each new sample weighs at least 1/window and old data fades
  // (an exponential moving estimate); 0 = every sample counts forever.
  explicit RunningNormalizer(int dim, double clip = 5.0, double min_stddev = 1e-4,
                             double window = 0.0);

  int dim() const { return static_cast<int>(mean_.size()); }
  double count() const { return count_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  Eigen::VectorXd variance() const;                  // population variance; 0 before two samples
  const Eigen::VectorXd& m2() const { return m2_; }  // sum of squared deviations

  // Sets the statistics as saved (checkpoints). Throws std::invalid_argument
  // on a size mismatch, a negative count or non-finite values.
  void restore(double count, const Eigen::VectorXd& mean, const Eigen::VectorXd& m2);

  // Adds the columns of `batch` (dim x n). Throws std::invalid_argument on a
  // dimension mismatch or a non-finite value.
  void update(const Eigen::Ref<const Eigen::MatrixXf>& batch);
  // Merges another normaliser's statistics (Chan et al. 1979).
  void merge(const RunningNormalizer& other);

  // Normalises the columns of x in place with the current statistics.
  void normalize(Eigen::Ref<Eigen::MatrixXf> x) const;

  policy::NormalizerState export_state() const;

 private:
  void merge_moments(double n_b, const Eigen::VectorXd& mean_b, const Eigen::VectorXd& m2_b);
  void refresh_cache();
  void forget_beyond_window();
  double count_ = 0.0;
  Eigen::VectorXd mean_;
  Eigen::VectorXd m2_;  // sum of squared deviations from the mean
  double clip_;
  double min_stddev_;
  double window_;
  Eigen::VectorXf scale_cache_;  // 1/stddev, refreshed on update
  Eigen::VectorXf mean_cache_;
};

}  // namespace freefloat::learner
