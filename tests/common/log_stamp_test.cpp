#include "freefloat/common/log_stamp.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <sstream>

namespace freefloat::common {
namespace {

using namespace std::chrono;

TEST(LogStamp, FormatsUtcWithMilliseconds) {
  const system_clock::time_point t{milliseconds(1797836462345)};  // 2026-12-21T07:01:02.345Z
  EXPECT_EQ(iso8601_utc(t), "2026-12-21T07:01:02.345Z");
  EXPECT_EQ(iso8601_utc(system_clock::time_point{}), "1970-01-01T00:00:00.000Z");
}

TEST(LogStamp, EveryLineStartsWithTheTimeItsFirstCharacterWasWritten) {
  std::ostringstream out;
  int calls = 0;
  {
    const StampedLines stamped(out, [&] {
      return system_clock::time_point{milliseconds(1797836462000 + 1000 * calls++)};
    });
    out << "[learner] started\n[learner] two";
    out << " parts\n";
    out << 'x' << '\n';
    out << std::flush;
  }
  out << "after\n";  // the stream's own buffer is back: no stamp
  EXPECT_EQ(out.str(),
            "2026-12-21T07:01:02.000Z [learner] started\n"
            "2026-12-21T07:01:03.000Z [learner] two parts\n"
            "2026-12-21T07:01:04.000Z x\n"
            "after\n");
  EXPECT_EQ(calls, 3);
}

}  // namespace
}  // namespace freefloat::common
