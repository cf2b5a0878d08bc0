# actors: experience collection — an EnvPool stepped with a policy plus
# exploration noise, turned into (n-step) replay transitions. Used by the
# single-process trainer and by the actor service of the cluster.
file(GLOB FREEFLOAT_ACTORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_actors ${FREEFLOAT_ACTORS_SOURCES})
add_library(freefloat::actors ALIAS freefloat_actors)
target_include_directories(freefloat_actors PUBLIC include PRIVATE src)
target_link_libraries(freefloat_actors
  PUBLIC freefloat::envs freefloat::learner freefloat::common
  PRIVATE freefloat_flags)
