# report: self-contained HTML evaluation/training reports with their figures
# as JSON, and the reproduction of the dissertation's tables (issue 7,
# docs/reports.md, docs/results.md).
file(GLOB FREEFLOAT_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_report ${FREEFLOAT_REPORT_SOURCES})
add_library(freefloat::report ALIAS freefloat_report)
target_include_directories(freefloat_report PUBLIC include PRIVATE src ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(freefloat_report
  PUBLIC freefloat::evaluator freefloat::envs freefloat::common
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
