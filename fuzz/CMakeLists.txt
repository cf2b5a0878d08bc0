# Fuzz targets (FREEFLOAT_FUZZ=ON, clang only): scripts/fuzz-codec.sh
# configures a build with them and runs the codec target as a benchmark.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FREEFLOAT_FUZZ needs clang (libFuzzer): CXX=clang++ CC=clang cmake ... "
                      "(scripts/fuzz-codec.sh does this)")
endif()
add_executable(freefloat_codec_fuzz codec_fuzz.cpp)
target_link_libraries(freefloat_codec_fuzz PRIVATE freefloat::transport freefloat_flags)
target_link_options(freefloat_codec_fuzz PRIVATE -fsanitize=fuzzer)
add_executable(freefloat_codec_fuzz_seeds write_seeds.cpp)
target_link_libraries(freefloat_codec_fuzz_seeds PRIVATE freefloat::transport freefloat_flags)
