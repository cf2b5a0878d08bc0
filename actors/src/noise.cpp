#include "freefloat/actors/noise.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::actors {

GaussianNoise::GaussianNoise(int dim, double sigma, std::uint64_t seed)
    : dim_(dim), sigma_(sigma), rng_(seed) {
  if (dim <= 0 || !(sigma >= 0)) {
    throw std::invalid_argument("GaussianNoise: need dim >= 1 and sigma >= 0, got dim=" +
                                std::to_string(dim) + " sigma=" + std::to_string(sigma));
  }
}

void GaussianNoise::sample(float* out) {
  for (int i = 0; i < dim_; ++i) out[i] = static_cast<float>(sigma_ * rng_.normal());
}

OrnsteinUhlenbeckNoise::OrnsteinUhlenbeckNoise(int dim, double theta, double sigma, double dt,
                                               std::uint64_t seed, double mu)
    : dim_(dim),
      theta_(theta),
      sigma_(sigma),
      dt_(dt),
      mu_(mu),
      x_(static_cast<std::size_t>(dim > 0 ? dim : 0), mu),
      rng_(seed) {
  if (dim <= 0 || !(theta >= 0) || !(sigma >= 0) || !(dt > 0)) {
    throw std::invalid_argument(
        "OrnsteinUhlenbeckNoise: need dim >= 1, theta >= 0, sigma >= 0, dt > 0; got dim=" +
        std::to_string(dim) + " theta=" + std::to_string(theta) +
        " sigma=" + std::to_string(sigma) + " dt=" + std::to_string(dt));
  }
}

void OrnsteinUhlenbeckNoise::reset() {
  for (double& x : x_) x = mu_;
}

void OrnsteinUhlenbeckNoise::sample(float* out) {
  const double s = sigma_ * std::sqrt(dt_);
  for (int i = 0; i < dim_; ++i) {
    double& x = x_[static_cast<std::size_t>(i)];
    x += theta_ * (mu_ - x) * dt_ + s * rng_.normal();
    out[i] = static_cast<float>(x);
  }
}

}  // namespace freefloat::actors
