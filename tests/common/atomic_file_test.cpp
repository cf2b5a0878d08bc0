// write_file_atomically / read_file: contents, replacement, no leftovers,
// errors naming the path; relative and absolute targets (the directory
// fsync after the rename must find the directory either way).
#include "freefloat/common/atomic_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace freefloat::common {
namespace {

namespace fs = std::filesystem;

TEST(AtomicFile, WritesReplacesAndLeavesNoTemporaryFile) {
  const fs::path dir = fs::temp_directory_path() / ("ff-atomic-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "a.txt").string();
  write_file_atomically(path, "first");
  EXPECT_EQ(read_file(path), "first");
  write_file_atomically(path, std::string(100000, 'x'));
  EXPECT_EQ(read_file(path), std::string(100000, 'x'));
  // A relative target (no directory part) beside the current directory.
  const fs::path cwd = fs::current_path();
  fs::current_path(dir);
  write_file_atomically("b.txt", "relative");
  fs::current_path(cwd);
  EXPECT_EQ(read_file((dir / "b.txt").string()), "relative");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  }
  EXPECT_EQ(files, 2);
  fs::remove_all(dir);
}

TEST(AtomicFile, ErrorsNameThePath) {
  try {
    write_file_atomically("/nonexistent-dir/x.txt", "x");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.txt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_file("/nonexistent-dir/y.txt"), std::runtime_error);
}

}  // namespace
}  // namespace freefloat::common
