# report: self-contained HTML evaluation/training reports with their figures
# as JSON (docs/reports.md).
file(GLOB FREEFLOAT_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# Chart.js (libjs-chart.js) and three.js (libjs-three), both MIT ("Expat"),
# are compiled into the binary so a report needs neither the network nor the
# packages when it is opened (docs/reports.md). Raw-string pieces stay under the 65 536 characters
# ISO C++ compilers must support (-Woverlength-strings under -Wpedantic).
set(FREEFLOAT_CHART_JS /usr/share/javascript/chart.js/chart.min.js CACHE FILEPATH
    "Chart.js 3.x UMD build (Debian libjs-chart.js)")
set(FREEFLOAT_THREE_JS /usr/share/javascript/three/three.min.js CACHE FILEPATH
    "three.js UMD build (Debian libjs-three)")
foreach(asset ${FREEFLOAT_CHART_JS} ${FREEFLOAT_THREE_JS})
  if(NOT EXISTS ${asset})
    message(FATAL_ERROR "report: ${asset} is missing; install libjs-chart.js and libjs-three "
                        "(scripts/install-deps.sh)")
  endif()
endforeach()

# freefloat_embed_pieces(VAR FILE): FILE's text as raw-string pieces for a
# configure_file template (reproduce/ embeds its configs with it too).
function(freefloat_embed_pieces var file)
  file(READ ${file} text)
  string(LENGTH "${text}" n)
  set(out "")
  set(pos 0)
  while(pos LESS n)
    string(SUBSTRING "${text}" ${pos} 60000 piece)
    string(APPEND out "R\"ffjs(${piece})ffjs\",\n")
    math(EXPR pos "${pos} + 60000")
  endwhile()
  set(${var} "${out}" PARENT_SCOPE)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
endfunction()

freefloat_embed_pieces(FREEFLOAT_CHART_PIECES ${FREEFLOAT_CHART_JS})
freefloat_embed_pieces(FREEFLOAT_THREE_PIECES ${FREEFLOAT_THREE_JS})
freefloat_embed_pieces(FREEFLOAT_REPORT_JS_PIECES ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js)
freefloat_embed_pieces(FREEFLOAT_REPORT_CSS_PIECES ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/embedded_assets.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cpp @ONLY)

add_library(freefloat_report ${FREEFLOAT_REPORT_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/embedded_assets.cpp)
add_library(freefloat::report ALIAS freefloat_report)
target_include_directories(freefloat_report PUBLIC include PRIVATE src ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(freefloat_report
  PUBLIC freefloat::training freefloat::evaluator freefloat::policy freefloat::envs freefloat::common
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
