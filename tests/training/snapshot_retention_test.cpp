#include "freefloat/training/snapshot_retention.hpp"

#include "freefloat/common/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

namespace freefloat::training {
namespace {

namespace fs = std::filesystem;

class RetentionDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/freefloat-retention-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/snapshots");
    fs::create_directories(dir_ + "/eval");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // What write_snapshot and an evaluation leave (the contents do not matter here).
  void snapshot(std::uint64_t version, bool evaluated = true) {
    std::ofstream(dir_ + "/snapshots/policy-" + std::to_string(version) + ".pb") << "x";
    if (evaluated)
      std::ofstream(dir_ + "/eval/policy-" + std::to_string(version) + ".json") << "{}";
  }
  void best(std::uint64_t version) {
    common::write_file_atomically(dir_ + "/best.json",
                                  "{\"policy_version\": " + std::to_string(version) +
                                      ", \"env_steps\": 1, \"episodes\": 1, \"success_rate\": 1, "
                                      "\"capture_avoid_rate\": 1, \"final_d_mean\": 0}");
  }
  std::set<std::uint64_t> on_disk() const {
    std::set<std::uint64_t> v;
    for (const auto& e : fs::directory_iterator(dir_ + "/snapshots")) {
      const std::string n = e.path().filename().string();
      v.insert(std::stoull(n.substr(7)));
    }
    return v;
  }
  std::string dir_;
};

// Versions 10, 20, ... 300, one per evaluation interval of 100 env steps.
TEST_F(RetentionDir, KeepsTheNewestEveryKthIntervalAndTheBest) {
  SnapshotRetention keep(dir_, {.keep_last = 5, .keep_every = 10}, 100);
  best(70);
  int removed = 0;
  for (std::uint64_t k = 1; k <= 30; ++k) {
    snapshot(10 * k);
    removed += keep.written(10 * k, 100 * k + 3);
  }
  // Newest 5 (intervals 26-30), intervals 10, 20 (30 is among the newest),
  // and the best, version 70.
  const std::set<std::uint64_t> want{70, 100, 200, 260, 270, 280, 290, 300};
  EXPECT_EQ(on_disk(), want);
  EXPECT_EQ(removed, 30 - 8);
}

TEST_F(RetentionDir, AnUnevaluatedSnapshotWaitsUntilTwiceKeepLastNewerOnesExist) {
  SnapshotRetention keep(dir_, {.keep_last = 2, .keep_every = 0}, 100);
  snapshot(1, false);
  keep.written(1, 100);
  for (std::uint64_t v = 2; v <= 4; ++v) {
    snapshot(v);
    keep.written(v, 100 * v);
  }
  EXPECT_EQ(on_disk(), (std::set<std::uint64_t>{1, 3, 4})) << "3 written since: it may be needed";
  snapshot(5);
  keep.written(5, 500);
  EXPECT_EQ(on_disk(), (std::set<std::uint64_t>{4, 5})) << "4 written since: it goes";
}

TEST_F(RetentionDir, KeepLastZeroKeepsEverything) {
  SnapshotRetention keep(dir_, {.keep_last = 0, .keep_every = 0}, 100);
  for (std::uint64_t v = 1; v <= 20; ++v) {
    snapshot(v);
    EXPECT_EQ(keep.written(v, 100 * v), 0);
  }
  EXPECT_EQ(on_disk().size(), 20u);
}

TEST_F(RetentionDir, FilesThatAreNotSnapshotsAreNeitherCountedNorRemoved) {
  std::ofstream(dir_ + "/snapshots/policy-9.pb") << "not a snapshot";
  std::ofstream(dir_ + "/snapshots/notes.txt") << "mine";
  SnapshotRetention keep(dir_, {.keep_last = 1, .keep_every = 0}, 100);
  EXPECT_EQ(keep.tracked(), 0u);
  for (std::uint64_t v = 10; v <= 12; ++v) {
    snapshot(v);
    keep.written(v, 100 * v);
  }
  EXPECT_TRUE(fs::exists(dir_ + "/snapshots/policy-9.pb"));
  EXPECT_TRUE(fs::exists(dir_ + "/snapshots/notes.txt"));
  EXPECT_FALSE(fs::exists(dir_ + "/snapshots/policy-10.pb"));
  EXPECT_TRUE(fs::exists(dir_ + "/snapshots/policy-12.pb"));
}

}  // namespace
}  // namespace freefloat::training
