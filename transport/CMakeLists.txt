# transport: the blocks the cluster services are composed of (docs/protocol.md):
# message codec + edge validation, ZeroMQ endpoints (PUSH/PULL ingest, PUB/SUB
# weights, REQ/REP with lazy-pirate retries), CURVE keys and a ZAP handler.
file(GLOB FREEFLOAT_TRANSPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(freefloat_transport ${FREEFLOAT_TRANSPORT_SOURCES})
add_library(freefloat::transport ALIAS freefloat_transport)
target_include_directories(freefloat_transport PUBLIC include PRIVATE src)
target_link_libraries(freefloat_transport
  PUBLIC freefloat::proto freefloat::common PkgConfig::ZMQ Threads::Threads
  PRIVATE freefloat_flags nlohmann_json::nlohmann_json)
