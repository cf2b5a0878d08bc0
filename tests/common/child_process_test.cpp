#include "freefloat/common/child_process.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>

namespace freefloat::common {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

class ChildProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ff-child-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string log(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

ChildProcess shell(const std::string& script, ChildProcessOptions options = {}) {
  return ChildProcess({"/bin/sh", "-c", script}, std::move(options));
}

TEST_F(ChildProcessTest, ReportsTheExitCodeAndWritesBothStreamsToTheLog) {
  ChildProcess p = shell("echo out; echo err >&2; exit 3", log_to(log("a.log")));
  EXPECT_EQ(p.wait(), 3);
  EXPECT_FALSE(p.running());
  EXPECT_EQ(p.exit_status(), 3);
  EXPECT_THAT(p.log(), HasSubstr("out\n"));
  EXPECT_THAT(p.log(), HasSubstr("err\n"));
}

TEST_F(ChildProcessTest, AppendsOrTruncatesTheLog) {
  shell("echo first", log_to(log("b.log"))).wait();
  ChildProcess appended = shell("echo second", log_to(log("b.log")));
  appended.wait();
  EXPECT_EQ(appended.log(), "first\nsecond\n");
  ChildProcess truncated = shell("echo third", log_to(log("b.log"), false));
  truncated.wait();
  EXPECT_EQ(truncated.log(), "third\n");
}

TEST_F(ChildProcessTest, PassesExtraEnvironmentOverTheInheritedOne) {
  ::setenv("FF_CHILD_INHERITED", "kept", 1);
  ::setenv("FF_CHILD_REPLACED", "old", 1);
  ChildProcessOptions options = log_to(log("c.log"));
  options.environment = {{"FF_CHILD_REPLACED", "new"}, {"FF_CHILD_NEW", "x"}};
  ChildProcess p = shell("echo $FF_CHILD_INHERITED $FF_CHILD_REPLACED $FF_CHILD_NEW", options);
  p.wait();
  EXPECT_EQ(p.log(), "kept new x\n");
}

TEST_F(ChildProcessTest, WaitForTimesOutOnARunningProcessAndStopEndsIt) {
  ChildProcess p = shell("exec sleep 30");
  EXPECT_FALSE(p.wait_for(50ms).has_value());
  EXPECT_TRUE(p.running());
  EXPECT_EQ(p.stop(5s), 128 + SIGTERM);
  EXPECT_FALSE(p.running());
}

TEST_F(ChildProcessTest, StopKillsAProcessThatIgnoresSigtermAfterTheGrace) {
  ChildProcess p =
      shell("trap '' TERM; echo ready; while :; do sleep 0.05; done", log_to(log("d.log")));
  for (int i = 0; i < 200 && p.log().empty(); ++i) std::this_thread::sleep_for(10ms);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(p.stop(200ms), 128 + SIGKILL);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 200ms);
}

TEST_F(ChildProcessTest, DestroyingARunningProcessKillsAndReapsIt) {
  pid_t pid = -1;
  {
    ChildProcess p = shell("exec sleep 30");
    pid = p.pid();
    ASSERT_GT(pid, 0);
  }
  EXPECT_EQ(::kill(pid, 0), -1);  // no such process: killed and reaped
  EXPECT_EQ(errno, ESRCH);
}

TEST_F(ChildProcessTest, MovingHandsTheProcessOver) {
  ChildProcess a = shell("exit 5");
  ChildProcess b = std::move(a);
  EXPECT_FALSE(a.running());
  EXPECT_EQ(b.wait(), 5);
}

TEST_F(ChildProcessTest, AProgramThatCannotStartIsAnErrorNamingIt) {
  try {
    ChildProcess p({"/nonexistent/freefloat-xyz", "--help"});
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/freefloat-xyz"));
    EXPECT_THAT(e.what(), HasSubstr("No such file"));
  }
  EXPECT_THROW(ChildProcess(std::vector<std::string>{}), std::invalid_argument);
}

TEST_F(ChildProcessTest, SearchesPathWhenAsked) {
  ChildProcessOptions options;
  options.search_path = true;
  ChildProcess p({"sh", "-c", "exit 4"}, options);
  EXPECT_EQ(p.wait(), 4);
}

TEST(DescribeExitStatus, NamesCodesAndSignals) {
  EXPECT_EQ(describe_exit_status(0), "exit code 0");
  EXPECT_EQ(describe_exit_status(2), "exit code 2");
  EXPECT_THAT(describe_exit_status(128 + SIGKILL), HasSubstr("killed by signal 9"));
}

}  // namespace
}  // namespace freefloat::common
