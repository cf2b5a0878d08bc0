#include "freefloat/common/random.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::common {

namespace {

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// 128-bit product for Lemire's method; __extension__ keeps -Wpedantic quiet.
__extension__ using Uint128 = unsigned __int128;

std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

std::uint64_t derive_seed(std::uint64_t base, std::uint64_t stream) {
  // Two rounds of SplitMix64 over (base, stream): neighbouring streams of the
  // same base give unrelated seeds, and (a, b) != (b, a).
  std::uint64_t state = base;
  const std::uint64_t first = splitmix64(state);
  state = first ^ (stream * 0xD1B54A32D192ED03ULL + 0x8BB84B93962EACC9ULL);
  return splitmix64(state);
}

Rng::Rng(std::uint64_t seed_value) { seed(seed_value); }

void Rng::seed(std::uint64_t seed_value) {
  std::uint64_t state = seed_value;
  for (auto& word : s_) word = splitmix64(state);
  has_spare_ = false;
  spare_normal_ = 0.0;
}

std::uint64_t Rng::next_u64() {
  // xoshiro256++ (Blackman & Vigna).
  const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

std::uint64_t Rng::below(std::uint64_t bound) {
  // Lemire's nearly divisionless method with rejection: exactly uniform.
  Uint128 product = static_cast<Uint128>(next_u64()) * bound;
  auto low = static_cast<std::uint64_t>(product);
  if (low < bound) {
    const std::uint64_t threshold = -bound % bound;
    while (low < threshold) {
      product = static_cast<Uint128>(next_u64()) * bound;
      low = static_cast<std::uint64_t>(product);
    }
  }
  return static_cast<std::uint64_t>(product >> 64);
}

double Rng::normal() {
  // Marsaglia polar method; the second value is kept for the next call.
  if (has_spare_) {
    has_spare_ = false;
    return spare_normal_;
  }
  double u = 0.0;
  double v = 0.0;
  double s = 0.0;
  do {
    u = uniform(-1.0, 1.0);
    v = uniform(-1.0, 1.0);
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_normal_ = v * factor;
  has_spare_ = true;
  return u * factor;
}

double Rng::normal(double mean, double stddev) { return mean + stddev * normal(); }

RngState Rng::state() const {
  RngState s;
  for (int i = 0; i < 4; ++i) s.words[static_cast<std::size_t>(i)] = s_[i];
  s.has_spare_normal = has_spare_;
  // A consumed spare leaves its old value behind; it has no meaning then.
  s.spare_normal_bits = has_spare_ ? std::bit_cast<std::uint64_t>(spare_normal_) : 0;
  return s;
}

void Rng::set_state(const RngState& s) {
  if (s.words[0] == 0 && s.words[1] == 0 && s.words[2] == 0 && s.words[3] == 0) {
    throw std::invalid_argument(
        "random stream state: all four xoshiro256++ words are 0 (not a state the generator can "
        "reach; the saved state is corrupt)");
  }
  const double spare = std::bit_cast<double>(s.spare_normal_bits);
  if (s.has_spare_normal && !std::isfinite(spare)) {
    throw std::invalid_argument(
        "random stream state: the cached normal value is not finite (bits " +
        std::to_string(s.spare_normal_bits) + ")");
  }
  if (!s.has_spare_normal && s.spare_normal_bits != 0) {
    throw std::invalid_argument("random stream state: spare_normal_bits is " +
                                std::to_string(s.spare_normal_bits) +
                                " but has_spare_normal is false (must be 0 then)");
  }
  for (int i = 0; i < 4; ++i) s_[i] = s.words[static_cast<std::size_t>(i)];
  has_spare_ = s.has_spare_normal;
  spare_normal_ = s.has_spare_normal ? spare : 0.0;
}

}  // namespace freefloat::common
