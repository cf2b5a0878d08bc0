// Seeded, portable random numbers.
//
// std::*_distribution is implementation-defined, so the same seed could give
// different episodes on another standard library. Everything that must be
// reproducible across processes and hosts (scenario draws, noise, network
// initialisation, replay sampling) uses Rng instead: xoshiro256++ seeded by
// SplitMix64, with distributions written here.
//
// Saving and restoring a stream (checkpoints): `RngState s = rng.state();`
// ... `rng.set_state(s);` continues the identical sequence. The state is
// plain fixed-width words with a defined meaning (below), so it can be
// written to a file on one host and read on another, unlike the object's bytes.
#pragma once

#include <array>
#include <cstdint>

namespace freefloat::common {

// The whole state of an Rng, portable:
//   words              xoshiro256++ state s[0..3]; never all zero (the
//                      generator would then return 0 forever);
//   has_spare_normal   normal() has a second value cached for its next call
//                      (the Marsaglia polar method makes them in pairs);
//   spare_normal_bits  that value as the bits of an IEEE-754 binary64
//                      (std::bit_cast), finite; 0 when has_spare_normal is false.
struct RngState {
  std::array<std::uint64_t, 4> words{};
  bool has_spare_normal = false;
  std::uint64_t spare_normal_bits = 0;
  bool operator==(const RngState&) const = default;
};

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

  RngState state() const;
  // Throws std::invalid_argument naming what is wrong (all-zero words, a
  // non-finite spare, spare bits without has_spare_normal); the Rng is then
  // unchanged.
  void set_state(const RngState& state);

 private:
  std::uint64_t s_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace freefloat::common
