// The codec fuzz target's corpus (fuzz/corpus/codec/, grown by
// scripts/fuzz-codec.sh) replayed through the same harness in every build,
// so the sanitizer build of CI checks each input that once found new code.
#include "codec_fuzz_harness.hpp"

#include "freefloat/common/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace freefloat::transport::testing {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(FREEFLOAT_SOURCE_DIR) / "fuzz" / "corpus" / "codec";

TEST(CodecFuzzCorpus, EverySeedIsAcceptedByItsOwnDecoder) {
  CodecFuzzHarness harness;
  for (const SeedFrame& seed : codec_seed_frames()) {
    EXPECT_NE(harness.decode(seed.bytes) & seed.kind, 0u) << seed.name;
    // A frame's checksum is checked: one bit flipped in it is refused by all.
    if (!seed.name.ends_with("-body")) {
      std::string damaged = seed.bytes;
      damaged.back() = static_cast<char>(damaged.back() ^ 1);
      EXPECT_EQ(harness.decode_frame(damaged), 0u) << seed.name;
    }
  }
}

TEST(CodecFuzzCorpus, TheReferenceChecksumIsTheCodecsOwn) {
  for (const SeedFrame& seed : codec_seed_frames()) {
    if (seed.name.ends_with("-body")) continue;
    EXPECT_EQ(with_trailer(seed.bytes.substr(0, seed.bytes.size() - kFrameTrailerBytes)),
              seed.bytes)
        << seed.name;
  }
}

TEST(CodecFuzzCorpus, EveryCommittedInputDecodesWithoutHarm) {
  ASSERT_TRUE(fs::is_directory(kCorpus)) << kCorpus;
  CodecFuzzHarness harness;
  int inputs = 0, accepted = 0;
  for (const auto& entry : fs::directory_iterator(kCorpus)) {
    const std::string bytes = common::read_file(entry.path().string());
    accepted += harness.decode(bytes) != 0u ? 1 : 0;
    ++inputs;
  }
  EXPECT_GE(inputs, 100) << "the corpus holds what a fuzzing run found";
  EXPECT_GE(accepted, 12) << "the seeds at least";
}

}  // namespace
}  // namespace freefloat::transport::testing
