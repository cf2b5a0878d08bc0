// The report in a real browser: headless Chromium (Debian `chromium`, from
// scripts/install-deps.sh) opens it from disk with no network, every chart
// and the 3-D view render without script errors, and a screenshot is kept in
// BUILD_DIR/test-output/report/ (docs/reports.md, "Browser check").
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/report/report.hpp"
#include "report_fixture.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

namespace freefloat::report {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const char* kChromium = "/usr/bin/chromium";

std::string quote(const std::string& s) { return "'" + s + "'"; }

// Chromium flags: no network, no first-run work, a fresh profile; WebGL on
// the SwiftShader software rasteriser, since the machine has no GPU.
std::string chromium(const fs::path& profile) {
  return std::string(kChromium) +
         " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
         " --disable-background-networking --disable-component-update --disable-sync"
         " --use-gl=angle --use-angle=swiftshader --enable-unsafe-swiftshader"
         " --enable-logging=stderr --v=0 --user-data-dir=" +
         quote(profile.string());
}

fs::path test_output_dir() {
  // FREEFLOAT_BINARY is BUILD_DIR/app/freefloat.
  const fs::path dir =
      fs::path(FREEFLOAT_BINARY).parent_path().parent_path() / "test-output" / "report";
  fs::create_directories(dir);
  return dir;
}

TEST(Browser, ReportRendersChartsAndThe3dReplayWithoutScriptErrors) {
  ASSERT_TRUE(fs::exists(kChromium))
      << kChromium << " is missing: bash scripts/install-deps.sh installs it";
  fixture::RunFixture run("browser", "obstacle", 300, 400);
  const fs::path out = test_output_dir();
  const ReportFiles files = write_run_report(run.dir(), (out / "report.html").string());
  const fs::path profile = out / "chromium-profile";
  fs::remove_all(profile);
  const std::string url = "file://" + fs::absolute(files.html).string();

  const fs::path dom = out / "dom.html";
  const fs::path log = out / "chromium.log";
  const std::string dump = chromium(profile) + " --virtual-time-budget=20000 --dump-dom " +
                           quote(url) + " > " + quote(dom.string()) + " 2> " + quote(log.string());
  ASSERT_EQ(std::system(dump.c_str()), 0) << dump << "\n" << common::read_file(log.string());
  const std::string page = common::read_file(dom.string());
  const std::string console = common::read_file(log.string());
  std::smatch status;
  ASSERT_TRUE(
      std::regex_search(page, status, std::regex(R"(<p id="report-status"[^>]*>([^<]*)</p>)")))
      << "no status element in the rendered page";
  const std::string text = status[1];
  EXPECT_THAT(page, HasSubstr("data-status=\"ok\"")) << text << "\n" << console;
  EXPECT_THAT(page, HasSubstr("data-replay=\"ok\"")) << text << "\n" << console;
  // summary + 7 episode plots + 3 training plots + region scatter.
  std::smatch charts;
  ASSERT_TRUE(std::regex_search(page, charts, std::regex(R"(data-charts="(\d+)\")"))) << text;
  EXPECT_GE(std::stoi(charts[1]), 11) << text;
  // The console: our line, and no uncaught error from any script.
  EXPECT_THAT(console, HasSubstr("freefloat-report: ok")) << console;
  EXPECT_THAT(console, ::testing::Not(HasSubstr("Uncaught"))) << console;

  const fs::path shot = out / "report.png";
  fs::remove(shot);
  fs::remove_all(profile);
  const std::string capture = chromium(profile) + " --virtual-time-budget=20000 --hide-scrollbars" +
                              " --window-size=1400,4200 --screenshot=" + quote(shot.string()) +
                              " " + quote(url) + " >> " + quote(log.string()) + " 2>&1";
  ASSERT_EQ(std::system(capture.c_str()), 0) << capture;
  ASSERT_TRUE(fs::exists(shot));
  EXPECT_GT(fs::file_size(shot), 50000u);  // a blank page compresses to a few kB
  std::cout << "screenshot: " << shot.string() << "\n";
  fs::remove_all(profile);
}

}  // namespace
}  // namespace freefloat::report
