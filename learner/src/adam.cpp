#include "freefloat/learner/adam.hpp"

#include "simd.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::learner {

namespace {

template <typename S>
inline void adam_loop(S* __restrict p, const S* __restrict g, S* __restrict m, S* __restrict v,
                      std::int64_t n, S b1, S b2, S lr, S inv_sqrt_c2, S eps, S scale) {
  const S a1 = S(1) - b1, a2 = S(1) - b2;
  for (std::int64_t i = 0; i < n; ++i) {
    const S gi = g[i] * scale;
    const S mi = b1 * m[i] + a1 * gi;
    const S vi = b2 * v[i] + a2 * gi * gi;
    m[i] = mi;
    v[i] = vi;
    p[i] -= lr * mi / (std::sqrt(vi) * inv_sqrt_c2 + eps);
  }
}

FREEFLOAT_CLONES void adam_f(float* p, const float* g, float* m, float* v, std::int64_t n, float b1,
                             float b2, float lr, float isc2, float eps, float scale) {
  adam_loop(p, g, m, v, n, b1, b2, lr, isc2, eps, scale);
}
void adam_d(double* p, const double* g, double* m, double* v, std::int64_t n, double b1, double b2,
            double lr, double isc2, double eps, double scale) {
  adam_loop(p, g, m, v, n, b1, b2, lr, isc2, eps, scale);
}
inline void adam_dispatch(float* p, const float* g, float* m, float* v, std::int64_t n, float b1,
                          float b2, float lr, float isc2, float eps, float scale) {
  adam_f(p, g, m, v, n, b1, b2, lr, isc2, eps, scale);
}
inline void adam_dispatch(double* p, const double* g, double* m, double* v, std::int64_t n,
                          double b1, double b2, double lr, double isc2, double eps, double scale) {
  adam_d(p, g, m, v, n, b1, b2, lr, isc2, eps, scale);
}

template <typename S>
inline void soft_loop(S* __restrict t, const S* __restrict o, std::int64_t n, S tau) {
  const S keep = S(1) - tau;
  for (std::int64_t i = 0; i < n; ++i) t[i] = tau * o[i] + keep * t[i];
}
FREEFLOAT_CLONES void soft_f(float* t, const float* o, std::int64_t n, float tau) {
  soft_loop(t, o, n, tau);
}

}  // namespace

template <typename Scalar>
BasicAdam<Scalar>::BasicAdam(std::int64_t size, AdamOptions options)
    : options_(options),
      m_(static_cast<std::size_t>(size), Scalar(0)),
      v_(static_cast<std::size_t>(size), Scalar(0)) {
  if (!(options.beta1 >= 0 && options.beta1 < 1) || !(options.beta2 >= 0 && options.beta2 < 1) ||
      !(options.epsilon > 0) || !(options.learning_rate >= 0)) {
    throw std::invalid_argument(
        "Adam: need 0 <= beta1 < 1, 0 <= beta2 < 1, epsilon > 0, learning_rate >= 0; got beta1=" +
        std::to_string(options.beta1) + " beta2=" + std::to_string(options.beta2) +
        " epsilon=" + std::to_string(options.epsilon) +
        " learning_rate=" + std::to_string(options.learning_rate));
  }
}

template <typename Scalar>
void BasicAdam<Scalar>::apply(Scalar* params, const Scalar* grad, std::int64_t begin,
                              std::int64_t end, Scalar grad_scale) {
  if (end <= begin) return;
  const double t = static_cast<double>(step_ < 1 ? 1 : step_);
  // Bias correction folded into the step size and the denominator, as PyTorch does.
  const double c1 = 1.0 - std::pow(options_.beta1, t);
  const double c2 = 1.0 - std::pow(options_.beta2, t);
  adam_dispatch(params + begin, grad + begin, m_.data() + begin, v_.data() + begin, end - begin,
                Scalar(options_.beta1), Scalar(options_.beta2), Scalar(options_.learning_rate / c1),
                Scalar(1.0 / std::sqrt(c2)), Scalar(options_.epsilon), grad_scale);
}

template <typename Scalar>
void BasicAdam<Scalar>::restore(std::int64_t step, const std::vector<Scalar>& m,
                                const std::vector<Scalar>& v) {
  if (step < 0 || m.size() != m_.size() || v.size() != v_.size()) {
    throw std::invalid_argument("Adam::restore: got step " + std::to_string(step) + " and " +
                                std::to_string(m.size()) + "/" + std::to_string(v.size()) +
                                " moments; expected step >= 0 and " + std::to_string(m_.size()) +
                                " of each");
  }
  step_ = step;
  m_ = m;
  v_ = v;
}

template class BasicAdam<float>;
template class BasicAdam<double>;

double clip_factor(double sumsq, double max_norm) {
  if (!(max_norm > 0)) return 1.0;
  const double norm = std::sqrt(sumsq);
  return norm > max_norm ? max_norm / norm : 1.0;
}

void soft_update(float* target, const float* online, std::int64_t begin, std::int64_t end,
                 float tau) {
  if (end > begin) soft_f(target + begin, online + begin, end - begin, tau);
}
void soft_update(double* target, const double* online, std::int64_t begin, std::int64_t end,
                 double tau) {
  if (end > begin) soft_loop(target + begin, online + begin, end - begin, tau);
}

}  // namespace freefloat::learner
