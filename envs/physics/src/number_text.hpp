// How the physics module writes numbers into its error messages.
#pragma once

#include <cstdio>
#include <string>

namespace freefloat::envs::detail {

// Six significant digits ("%g"): enough to find the offending value in a
// model file or a state, short enough for one line.
inline std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace freefloat::envs::detail
