// Files compiled into the binary (report/CMakeLists.txt): the JavaScript
// libraries and styles a report inlines.
#pragma once

#include <string>

namespace freefloat::report::detail {

std::string chart_js();    // Chart.js 3.9 (Debian libjs-chart.js), MIT
std::string three_js();    // three.js r111 (Debian libjs-three), MIT
std::string report_js();   // report/assets/report.js
std::string report_css();  // report/assets/report.css

}  // namespace freefloat::report::detail
