// How numbers are written into messages for people: one short form
// everywhere, so a value in an error reads the same whichever module raised it.
#pragma once

#include <cstdio>
#include <string>

namespace freefloat::common {

// Six significant digits ("0.125", "1e+06"): enough to find the offending
// value in a file, short enough for one line.
inline std::string short_number(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace freefloat::common
