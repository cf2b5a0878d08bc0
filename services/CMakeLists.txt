# services: the processes of the distributed training cluster:
# learner (replay + DDPG behind ingest/broadcast/request sockets), actor
# (Collector fed by broadcast weights), evaluator (follows snapshots), the
# local cluster launcher behind `freefloat train`, and the status/pull clients.
# They compose transport/ blocks with the training/ pieces (docs/operations.md).
file(GLOB FREEFLOAT_SERVICES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_services ${FREEFLOAT_SERVICES_SOURCES})
add_library(freefloat::services ALIAS freefloat_services)
target_include_directories(freefloat_services PUBLIC include PRIVATE src)
target_link_libraries(freefloat_services
  PUBLIC freefloat::training freefloat::transport freefloat::metrics freefloat::client freefloat::common
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
