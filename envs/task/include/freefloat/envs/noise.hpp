// Observation noise of spec §5 (dissertation eq. 5.5 / 5.6).
//
// A noisy scalar signal s is observed as s·(1 + n), n drawn independently for
// every scalar and every step: n ~ N(0, scale²) (kGaussian, eq. 5.5) or
// n ~ U(-scale, scale) (kUniform, eq. 5.6); scale = 0.1 is the dissertation's
// signal-to-noise ratio of 10/1. Noise touches the observation only; the
// reward, termination and success use the true state.
#pragma once

#include "freefloat/common/random.hpp"

#include <string>

namespace freefloat::envs {

enum class NoiseKind { kNone, kGaussian, kUniform };

struct NoiseConfig {
  NoiseKind kind = NoiseKind::kNone;
  double scale = 0.1;  // σ for kGaussian, half-width for kUniform
};

// "none" | "gaussian" | "uniform"; throws std::invalid_argument otherwise.
NoiseKind parse_noise_kind(const std::string& name);
const char* noise_kind_name(NoiseKind kind);

// The multiplicative factor (1 + n) for one scalar; exactly 1 for kNone
// (and then draws nothing, so noise-free episodes do not consume the stream).
double noise_factor(const NoiseConfig& config, common::Rng& rng);

}  // namespace freefloat::envs
