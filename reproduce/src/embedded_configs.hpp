// The reproduction configs compiled into the binary (reproduce/CMakeLists.txt),
// so `freefloat reproduce` runs from any directory.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace freefloat::reproduce::detail {

// configs/reproduce/<stem>.yaml as (stem, text), sorted by stem.
std::vector<std::pair<std::string, std::string>> reproduce_configs();
// configs/reproduce/overlays/<stem>.yaml as (stem, text), sorted by stem.
std::vector<std::pair<std::string, std::string>> reproduce_overlays();

}  // namespace freefloat::reproduce::detail
