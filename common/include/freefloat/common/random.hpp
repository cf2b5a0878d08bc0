// Seeded, portable random numbers.
//
// std::*_distribution is implementation-defined, so the same seed could give
// different episodes on another standard library. Everything that must be
// reproducible across processes and hosts (scenario draws, noise, network
// initialisation, replay sampling) uses Rng instead: xoshiro256++ seeded by
// SplitMix64, with distributions written here.
#pragma once

#include <cstdint>

namespace freefloat::common {

// Mixes a base seed and a stream index into an independent seed
// (e.g. run seed + actor id, or env seed + episode index).
std::uint64_t derive_seed(std::uint64_t base, std::uint64_t stream);

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0);
  void seed(std::uint64_t seed);

  std::uint64_t next_u64();
  double uniform();                          // [0, 1)
  double uniform(double lo, double hi);      // [lo, hi)
  std::uint64_t below(std::uint64_t bound);  // [0, bound), unbiased; bound > 0
  double normal();                           // N(0, 1)
  double normal(double mean, double stddev);

 private:
  std::uint64_t s_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace freefloat::common
