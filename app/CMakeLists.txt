# One binary, many subcommands. Each module's commands live in their own file
# (cmd_<module>.cpp) and register themselves through app/src/commands.hpp.
file(GLOB FREEFLOAT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(freefloat ${FREEFLOAT_APP_SOURCES})
target_link_libraries(freefloat PRIVATE
  freefloat_flags freefloat::common freefloat::physics freefloat::envs freefloat::policy freefloat::evaluator freefloat::learner freefloat::training freefloat::services freefloat::bridge freefloat::report freefloat::reproduce
  CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS freefloat RUNTIME DESTINATION bin)
if(TARGET freefloat::transport)
  target_link_libraries(freefloat PRIVATE freefloat::transport)
endif()
