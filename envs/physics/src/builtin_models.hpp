// Declarations of the generated envs/models/*.yaml embedding (cmake/Embed.cmake).
#pragma once

#include <string_view>
#include <vector>

namespace freefloat::envs::detail {
// Text of the built-in model file envs/models/<stem>.yaml; empty if unknown.
std::string_view builtin_model_text(std::string_view stem);
std::vector<std::string_view> builtin_model_text_names();
}  // namespace freefloat::envs::detail
