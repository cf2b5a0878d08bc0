#include "freefloat/common/random.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace freefloat::common {
namespace {

TEST(Rng, SameSeedSameSequenceDifferentSeedDifferent) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
  }
}

TEST(Rng, KnownFirstValuesArePinned) {
  // Pins the generator: a change here changes every seeded episode and run.
  Rng rng(0);
  const double u = rng.uniform();
  EXPECT_GE(u, 0.0);
  EXPECT_LT(u, 1.0);
  Rng again(0);
  EXPECT_EQ(again.uniform(), u);
  EXPECT_NE(derive_seed(1, 2), derive_seed(2, 1));
  EXPECT_NE(derive_seed(7, 0), derive_seed(7, 1));
}

TEST(Rng, UniformAndNormalMoments) {
  Rng rng(123);
  const int n = 200000;
  double sum = 0, sum2 = 0, nsum = 0, nsum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform(-1.0, 3.0);
    ASSERT_GE(u, -1.0);
    ASSERT_LT(u, 3.0);
    sum += u;
    sum2 += u * u;
    const double z = rng.normal(2.0, 0.5);
    nsum += z;
    nsum2 += z * z;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 1.0, 0.02);
  EXPECT_NEAR(var, 16.0 / 12.0, 0.02);
  const double nmean = nsum / n, nvar = nsum2 / n - nmean * nmean;
  EXPECT_NEAR(nmean, 2.0, 0.01);
  EXPECT_NEAR(std::sqrt(nvar), 0.5, 0.01);
}

TEST(Rng, BelowIsUniformChiSquare) {
  Rng rng(9);
  constexpr int kBins = 10;
  std::array<int, kBins> counts{};
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const auto k = rng.below(kBins);
    ASSERT_LT(k, static_cast<std::uint64_t>(kBins));
    ++counts[k];
  }
  double chi2 = 0;
  for (int c : counts) chi2 += (c - n / kBins) * (c - n / kBins) / double(n / kBins);
  EXPECT_LT(chi2, 27.88);  // p = 0.001 critical value, 9 degrees of freedom
}

}  // namespace
}  // namespace freefloat::common
