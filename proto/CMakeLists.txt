# Every .proto here becomes part of freefloat_proto (messages on the wire and
# in files: snapshots, checkpoints, cluster messages). See docs/protocol.md.
file(GLOB FREEFLOAT_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
add_library(freefloat_proto ${FREEFLOAT_PROTO_FILES})
# protoc writes into PROTOC_OUT_DIR but does not create it; Ninja makes the
# output folders of a rule itself, Unix Makefiles do not.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/freefloat/proto)
add_library(freefloat::proto ALIAS freefloat_proto)
protobuf_generate(TARGET freefloat_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/freefloat/proto)
target_include_directories(freefloat_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(freefloat_proto PUBLIC protobuf::libprotobuf)
# Generated sources define the same file-local tables; each compiles alone.
set_target_properties(freefloat_proto PROPERTIES UNITY_BUILD OFF)
