// Comma-separated numbers as command lines and testbed tools take them
// ("1.095,0.151,0.638"): one parser, so every option reads them alike.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace freefloat::common {

// The finite numbers of `text`, separated by commas (whitespace around a
// number is allowed). On a field that is not one (empty, trailing text, NaN,
// infinite) returns nullopt and, if `bad_field` is given, that field, so the
// caller can name it in its own message.
std::optional<std::vector<double>> parse_number_list(const std::string& text,
                                                     std::string* bad_field = nullptr);

}  // namespace freefloat::common
