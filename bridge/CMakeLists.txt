# bridge: from a trained policy to FANUC joint streams on the HIL testbed
# (spec §8, docs/bridge.md): M-20iD/25 kinematics and Ceres IK,
# kinematic equivalence, capture-mission planning, trajectory shaping, the
# safety layer, gravity compensation, the Stream Motion protocol and client,
# the robot simulator, and the long-running bridge service.
find_package(Ceres REQUIRED)
file(GLOB FREEFLOAT_BRIDGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_bridge ${FREEFLOAT_BRIDGE_SOURCES})
add_library(freefloat::bridge ALIAS freefloat_bridge)
target_include_directories(freefloat_bridge PUBLIC include PRIVATE src)
target_link_libraries(freefloat_bridge
  PUBLIC freefloat::policy freefloat::envs freefloat::physics freefloat::common freefloat::transport freefloat::metrics
         Eigen3::Eigen
  PRIVATE freefloat_flags freefloat::client Ceres::ceres PkgConfig::ZMQ
          nlohmann_json::nlohmann_json yaml-cpp)
