// The scenario files of envs/scenarios/, embedded by cmake/Embed.cmake.
#pragma once

#include <string_view>
#include <vector>

namespace freefloat::envs::detail {
std::string_view builtin_scenario_text(std::string_view stem);
std::vector<std::string_view> builtin_scenario_text_names();
}  // namespace freefloat::envs::detail
