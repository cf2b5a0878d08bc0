file(GLOB FREEFLOAT_TASK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB FREEFLOAT_SCENARIO_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/envs/scenarios/*.yaml)
freefloat_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_scenarios.cpp
  NAMESPACE freefloat::envs::detail FUNCTION builtin_scenario_text FILES ${FREEFLOAT_SCENARIO_FILES})
add_library(freefloat_envs ${FREEFLOAT_TASK_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenarios.cpp)
add_library(freefloat::envs ALIAS freefloat_envs)
target_include_directories(freefloat_envs PUBLIC include PRIVATE src)
target_link_libraries(freefloat_envs
  PUBLIC freefloat::physics freefloat::common Eigen3::Eigen Threads::Threads
  PRIVATE freefloat_flags)
