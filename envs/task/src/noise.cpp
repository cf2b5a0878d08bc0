#include "freefloat/envs/noise.hpp"

#include <stdexcept>

namespace freefloat::envs {

NoiseKind parse_noise_kind(const std::string& name) {
  if (name == "none") return NoiseKind::kNone;
  if (name == "gaussian") return NoiseKind::kGaussian;
  if (name == "uniform") return NoiseKind::kUniform;
  throw std::invalid_argument("noise kind '" + name +
                              "' is not one of: none, gaussian (eq. 5.5), uniform (eq. 5.6)");
}

const char* noise_kind_name(NoiseKind kind) {
  switch (kind) {
    case NoiseKind::kGaussian:
      return "gaussian";
    case NoiseKind::kUniform:
      return "uniform";
    case NoiseKind::kNone:
      break;
  }
  return "none";
}

double noise_factor(const NoiseConfig& config, common::Rng& rng) {
  switch (config.kind) {
    case NoiseKind::kGaussian:
      return 1.0 + rng.normal(0.0, config.scale);
    case NoiseKind::kUniform:
      return 1.0 + rng.uniform(-config.scale, config.scale);
    case NoiseKind::kNone:
      break;
  }
  return 1.0;
}

}  // namespace freefloat::envs
