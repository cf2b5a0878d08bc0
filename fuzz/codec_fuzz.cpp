// Coverage-guided fuzzing of the cluster's message codec (libFuzzer): every
// decoder on every input, under AddressSanitizer and UBSan. Built and run by
// scripts/fuzz-codec.sh (docs/protocol.md, "Fuzzing").
#include "../tests/transport/codec_fuzz_harness.hpp"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static freefloat::transport::testing::CodecFuzzHarness harness;
  harness.decode(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
