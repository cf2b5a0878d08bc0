file(GLOB FREEFLOAT_PHYSICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB FREEFLOAT_MODEL_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/envs/models/*.yaml)
freefloat_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_models.cpp
  NAMESPACE freefloat::envs::detail FUNCTION builtin_model_text FILES ${FREEFLOAT_MODEL_FILES})
add_library(freefloat_physics ${FREEFLOAT_PHYSICS_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/builtin_models.cpp)
add_library(freefloat::physics ALIAS freefloat_physics)
target_include_directories(freefloat_physics PUBLIC include PRIVATE src)
target_link_libraries(freefloat_physics
  PUBLIC freefloat::common Eigen3::Eigen
  PRIVATE freefloat_flags PkgConfig::ODE)
