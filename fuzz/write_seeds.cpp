// Writes the codec fuzz corpus's seed frames (one valid frame of each kind)
// into a directory: freefloat_codec_fuzz_seeds DIR.
#include "../tests/transport/codec_fuzz_harness.hpp"

#include <filesystem>
#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " CORPUS_DIR\n";
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  for (const auto& seed : freefloat::transport::testing::codec_seed_frames()) {
    std::ofstream out(dir / seed.name, std::ios::binary);
    out << seed.bytes;
    if (!out) {
      std::cerr << "cannot write " << (dir / seed.name) << "\n";
      return 1;
    }
  }
  return 0;
}
