// Adam (Kingma & Ba 2015) with bias correction, on a flat parameter array,
// and the soft target update of DDPG. Both are elementwise, so they can be
// split over threads by index range with bit-identical results.
#pragma once

#include <cstdint>
#include <vector>

namespace freefloat::learner {

struct AdamOptions {
  double learning_rate = 1e-3;  // spec §6: learning rate 0.001
  double beta1 = 0.9;           // Kingma & Ba defaults
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

// Moments are kept in Scalar (float for training, as PyTorch does: the update
// is memory- and sqrt-bound, double would cost ~2x per update).
template <typename Scalar>
class BasicAdam {
 public:
  // Throws std::invalid_argument naming the bad option.
  BasicAdam(std::int64_t size, AdamOptions options);

  // Advances the step counter; call once per update, before apply().
  void begin_step() { ++step_; }
  std::int64_t step() const { return step_; }

  // p[i] -= lr/(1-b1^t) * m[i] / (sqrt(v[i]/(1-b2^t)) + eps) for i in
  // [begin, end), the gradient multiplied by `grad_scale` first (1, or the
  // clipping factor). Threads may call it on disjoint ranges.
  void apply(Scalar* params, const Scalar* grad, std::int64_t begin, std::int64_t end,
             Scalar grad_scale = Scalar(1));

  const AdamOptions& options() const { return options_; }
  std::int64_t size() const { return static_cast<std::int64_t>(m_.size()); }

  // Moments and step counter, for checkpoints (training/checkpoint.hpp).
  const std::vector<Scalar>& first_moment() const { return m_; }
  const std::vector<Scalar>& second_moment() const { return v_; }
  // Throws std::invalid_argument unless both have size() entries and step >= 0.
  void restore(std::int64_t step, const std::vector<Scalar>& m, const std::vector<Scalar>& v);

 private:
  AdamOptions options_;
  std::vector<Scalar> m_;
  std::vector<Scalar> v_;
  std::int64_t step_ = 0;
};

using Adam = BasicAdam<float>;
extern template class BasicAdam<float>;
extern template class BasicAdam<double>;

// Factor by which to scale a gradient of squared norm `sumsq` so that its norm
// is at most `max_norm`; 1 when max_norm <= 0 (clipping off) or already within.
double clip_factor(double sumsq, double max_norm);

// target[i] = tau * online[i] + (1 - tau) * target[i] for i in [begin, end).
void soft_update(float* target, const float* online, std::int64_t begin, std::int64_t end,
                 float tau);
void soft_update(double* target, const double* online, std::int64_t begin, std::int64_t end,
                 double tau);

}  // namespace freefloat::learner
