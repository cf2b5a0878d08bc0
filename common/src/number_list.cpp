#include "freefloat/common/number_list.hpp"

#include <cctype>
#include <cmath>
#include <exception>
#include <sstream>

namespace freefloat::common {

std::optional<std::vector<double>> parse_number_list(const std::string& text,
                                                     std::string* bad_field) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string field; std::getline(in, field, ',');) {
    std::size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(field, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < field.size() && std::isspace(static_cast<unsigned char>(field[used]))) ++used;
    if (used == 0 || used != field.size() || !std::isfinite(x)) {
      if (bad_field != nullptr) *bad_field = field;
      return std::nullopt;
    }
    values.push_back(x);
  }
  return values;
}

}  // namespace freefloat::common
