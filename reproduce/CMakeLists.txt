# reproduce: the dissertation's tables trained case by case on the local
# cluster and set beside its figures (`freefloat reproduce`), and the learning
# benchmark (`freefloat bench learning`); docs/results.md, docs/learning.md.
# The case configs and overlays (configs/reproduce/) are compiled in, so both
# run from any directory.
file(GLOB FREEFLOAT_REPRODUCE_CONFIGS CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/configs/reproduce/*.yaml)
set(FREEFLOAT_REPRODUCE_ENTRIES "")
foreach(cfg ${FREEFLOAT_REPRODUCE_CONFIGS})
  get_filename_component(stem ${cfg} NAME_WLE)  # NAME_WE would cut "s5.3.1-..." at the first dot
  freefloat_embed_pieces(pieces ${cfg})
  string(APPEND FREEFLOAT_REPRODUCE_ENTRIES "    {\"${stem}\", join({${pieces}})},\n")
endforeach()
file(GLOB FREEFLOAT_REPRODUCE_OVERLAYS CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/configs/reproduce/overlays/*.yaml)
set(FREEFLOAT_OVERLAY_ENTRIES "")
foreach(cfg ${FREEFLOAT_REPRODUCE_OVERLAYS})
  get_filename_component(stem ${cfg} NAME_WLE)
  freefloat_embed_pieces(pieces ${cfg})
  string(APPEND FREEFLOAT_OVERLAY_ENTRIES "    {\"${stem}\", join({${pieces}})},\n")
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/embedded_configs.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/embedded_configs.cpp @ONLY)

add_library(freefloat_reproduce
  src/reproduce.cpp
  src/learning_bench.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_configs.cpp)
add_library(freefloat::reproduce ALIAS freefloat_reproduce)
target_include_directories(freefloat_reproduce PUBLIC include PRIVATE src)
target_link_libraries(freefloat_reproduce
  PUBLIC freefloat::common
  PRIVATE freefloat_flags freefloat::report freefloat::training freefloat::evaluator
          freefloat::policy nlohmann_json::nlohmann_json)
