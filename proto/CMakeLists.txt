# Every .proto here becomes part of freefloat_proto (messages on the wire and
# in files: snapshots, checkpoints, cluster messages). See docs/protocol.md.
file(GLOB FREEFLOAT_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
add_library(freefloat_proto ${FREEFLOAT_PROTO_FILES})
add_library(freefloat::proto ALIAS freefloat_proto)
protobuf_generate(TARGET freefloat_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/freefloat/proto)
target_include_directories(freefloat_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(freefloat_proto PUBLIC protobuf::libprotobuf)
