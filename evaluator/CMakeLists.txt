# evaluator: scores a policy on fixed, seeded evaluation suites (spec §6).
file(GLOB FREEFLOAT_EVALUATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_evaluator ${FREEFLOAT_EVALUATOR_SOURCES})
add_library(freefloat::evaluator ALIAS freefloat_evaluator)
target_include_directories(freefloat_evaluator PUBLIC include PRIVATE src)
target_link_libraries(freefloat_evaluator
  PUBLIC freefloat::policy freefloat::envs freefloat::common
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
