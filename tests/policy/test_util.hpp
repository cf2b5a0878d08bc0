// Helpers shared by the policy tests: a per-test scratch directory and
// binary float files for talking to external evaluators (cc, python3).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>

namespace freefloat::policy::testing {

// A fresh directory named after the running test; removed by the destructor.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("freefloat_policy_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void write_floats(const std::string& path, const float* data, std::size_t n) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(n * sizeof(float)));
}

inline Eigen::MatrixXf read_floats(const std::string& path, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXf m(rows, cols);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(m.data()),
          static_cast<std::streamsize>(m.size() * sizeof(float)));
  if (in.gcount() != static_cast<std::streamsize>(m.size() * sizeof(float))) {
    ADD_FAILURE() << path << ": expected " << m.size() << " floats, got " << in.gcount()
                  << " bytes";
  }
  return m;
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace freefloat::policy::testing
