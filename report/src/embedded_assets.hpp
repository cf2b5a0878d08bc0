// Files compiled into the binary (report/CMakeLists.txt): the JavaScript
// libraries and styles a report inlines, and the reproduction configs.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace freefloat::report::detail {

std::string chart_js();    // Chart.js 3.9 (Debian libjs-chart.js), MIT
std::string three_js();    // three.js r111 (Debian libjs-three), MIT
std::string report_js();   // report/assets/report.js
std::string report_css();  // report/assets/report.css
// configs/reproduce/<stem>.yaml as (stem, text), sorted by stem.
std::vector<std::pair<std::string, std::string>> reproduce_configs();
// configs/reproduce/overlays/<stem>.yaml as (stem, text), sorted by stem.
std::vector<std::pair<std::string, std::string>> reproduce_overlays();

}  // namespace freefloat::report::detail
