#include "freefloat/common/number_list.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace freefloat::common {
namespace {

TEST(NumberList, ReadsFiniteNumbersAndNamesTheFirstFieldThatIsNot) {
  EXPECT_EQ(parse_number_list("1.095, 0.151 ,-2e-3"), (std::vector<double>{1.095, 0.151, -2e-3}));
  EXPECT_EQ(parse_number_list("7"), std::vector<double>{7.0});
  std::string bad;
  for (const char* text : {"1,x,3", "1,,3", "1,2abc", "1,nan", "inf,1", "1e999"}) {
    bad.clear();
    EXPECT_FALSE(parse_number_list(text, &bad).has_value()) << text;
    EXPECT_FALSE(std::string(text).find(bad) == std::string::npos) << text << ": " << bad;
  }
  EXPECT_FALSE(parse_number_list("1,x,3", &bad).has_value());
  EXPECT_EQ(bad, "x");
  EXPECT_FALSE(parse_number_list("1,2abc").has_value());  // no field asked for: still refused
}

}  // namespace
}  // namespace freefloat::common
