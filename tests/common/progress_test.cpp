// Progress lines: the ETA and how it prints durations.
#include "freefloat/common/progress.hpp"

#include <gtest/gtest.h>

namespace freefloat::common {
namespace {

TEST(Progress, EtaIsTheFirstBudgetToEnd) {
  // Step budget only: what is left at the current rate.
  EXPECT_DOUBLE_EQ(remaining_seconds(50'000, 200'000, 1'000.0, 60.0, 0.0), 150.0);
  // Time budget only (no step budget, or no rate yet).
  EXPECT_DOUBLE_EQ(remaining_seconds(50'000, 0, 1'000.0, 60.0, 5.0), 240.0);
  EXPECT_DOUBLE_EQ(remaining_seconds(50'000, 200'000, 0.0, 60.0, 5.0), 240.0);
  // Both: the earlier one.
  EXPECT_DOUBLE_EQ(remaining_seconds(50'000, 200'000, 1'000.0, 60.0, 2.0), 60.0);
  EXPECT_DOUBLE_EQ(remaining_seconds(190'000, 200'000, 1'000.0, 60.0, 5.0), 10.0);
  // Neither: no ETA. Past a budget: 0, never negative.
  EXPECT_LT(remaining_seconds(50'000, 0, 1'000.0, 60.0, 0.0), 0.0);
  EXPECT_LT(remaining_seconds(50'000, 200'000, 0.0, 60.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(remaining_seconds(210'000, 200'000, 1'000.0, 400.0, 5.0), 0.0);
}

TEST(Progress, DurationsReadAsSecondsMinutesOrHours) {
  EXPECT_EQ(format_duration(0.0), "0 s");
  EXPECT_EQ(format_duration(42.4), "42 s");
  EXPECT_EQ(format_duration(59.6), "1 min 00 s");
  EXPECT_EQ(format_duration(185.0), "3 min 05 s");
  EXPECT_EQ(format_duration(2 * 3600 + 7 * 60 + 30), "2 h 07 min");
  EXPECT_EQ(format_duration(-5.0), "0 s");
}

}  // namespace
}  // namespace freefloat::common
