#include "freefloat/report/report.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "report_fixture.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <regex>

namespace freefloat::report {
namespace {

using fixture::RunFixture;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(common::read_file(path));
}

// The figures inlined in the page, decoded the way the page does.
nlohmann::json inlined_figures(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"report-data\">";
  const auto a = html.find(open);
  EXPECT_NE(a, std::string::npos);
  const auto b = html.find("</script>", a);
  return nlohmann::json::parse(html.substr(a + open.size(), b - a - open.size()));
}

bool any_contains(const std::vector<std::string>& list, const std::string& part) {
  for (const auto& s : list) {
    if (s.find(part) != std::string::npos) return true;
  }
  return false;
}

TEST(RunReport, WritesHtmlAndJsonWithEveryFigure) {
  RunFixture run("full", "obstacle");
  ReportOptions options;
  options.moving_average = 4;
  const ReportFiles files = write_run_report(run.dir(), "", options);
  EXPECT_EQ(files.html, (run.path() / "report.html").string());
  EXPECT_EQ(files.json, (run.path() / "report.json").string());
  const auto f = read_json(files.json);
  for (const char* key : {"training", "evaluation", "trace", "regions", "base_disturbance",
                          "snapshot", "scenario", "messages", "title"}) {
    EXPECT_TRUE(f.contains(key)) << key;
  }
  EXPECT_EQ(f["kind"], "run");
  EXPECT_EQ(f["evaluation"]["episodes"], 4);  // the run's evaluation.episodes
  EXPECT_EQ(f["snapshot"]["version"], 3);
  // 40 good episodes; the two broken lines are skipped and named.
  const auto& tr = f["training"];
  ASSERT_EQ(tr["episodes"]["return"].size(), 40u);
  EXPECT_EQ(tr["return_moving_average"][0].get<double>(), -100.0);
  // Moving average over 4: episodes 7..10 have returns -94..-91.
  EXPECT_DOUBLE_EQ(tr["return_moving_average"][9].get<double>(), (-94 - 93 - 92 - 91) / 4.0);
  EXPECT_DOUBLE_EQ(tr["success_rate_moving"][9].get<double>(), 0.25);
  EXPECT_EQ(tr["evaluations"]["env_steps"].size(), 3u);
  EXPECT_EQ(tr["progress"]["env_steps"].size(), 3u);
  EXPECT_TRUE(any_contains(files.messages, "episodes.jsonl:41: not a JSON object"));
  EXPECT_TRUE(
      any_contains(files.messages, "episodes.jsonl:42: \"return\" missing or not a finite"));
  EXPECT_TRUE(any_contains(files.messages, "metrics.jsonl:7: not a JSON object"));
  EXPECT_EQ(f["messages"].size(), files.messages.size());
  // Trace: reset + 40 steps (the fixture's episode length), six joints.
  EXPECT_EQ(f["trace"]["time"].size(), 41u);
  EXPECT_EQ(f["trace"]["torque"].size(), 6u);
  EXPECT_EQ(f["base_disturbance"]["position"][0].size(), 41u);
  EXPECT_EQ(f["base_disturbance"]["position"][0][0].get<double>(), 0.0);
  EXPECT_TRUE(f["regions"]["fixed_target"].get<bool>());  // `obstacle` has a fixed target
  // The page carries the same figures.
  const std::string html = common::read_file(files.html);
  EXPECT_EQ(inlined_figures(html)["training"]["episodes"]["return"].size(), 40u);
}

TEST(RunReport, IsSelfContained) {
  RunFixture run("offline", "reach", 4, 10);
  const ReportFiles files = write_run_report(run.dir(), (run.path() / "x" / "r.html").string());
  const std::string html = common::read_file(files.html);
  EXPECT_EQ(files.json, (run.path() / "x" / "r.json").string());
  // Nothing is fetched: no external scripts, styles, images or frames.
  EXPECT_FALSE(std::regex_search(html, std::regex(R"(<script[^>]*\ssrc=)")));
  EXPECT_FALSE(std::regex_search(html, std::regex(R"(<link[\s>])")));
  EXPECT_FALSE(std::regex_search(html, std::regex(R"(<(img|iframe)[\s>])")));
  EXPECT_THAT(html, HasSubstr("Chart.js v3"));          // the library's own banner, inlined
  EXPECT_THAT(html, HasSubstr("THREE.WebGLRenderer"));  // report.js uses the inlined three.js
  EXPECT_THAT(html, HasSubstr("REVISION"));
  EXPECT_THAT(html, HasSubstr("id=\"report-status\""));
}

TEST(RunReport, MissingEpisodesFileIsANoteNotAFailure) {
  RunFixture run("noepisodes", "reach", /*episodes=*/0, 10);
  const ReportFiles files = write_run_report(run.dir());
  EXPECT_TRUE(any_contains(files.messages, "episodes.jsonl not found"));
  const auto f = read_json(files.json);
  EXPECT_EQ(f["training"]["episodes"]["return"].size(), 0u);
  EXPECT_EQ(f["training"]["progress"]["env_steps"].size(), 3u);  // shown instead
}

TEST(RunReport, MissingMetricsIsANote) {
  RunFixture run("nometrics", "reach", 4, 10);
  fs::remove(run.path() / "metrics.jsonl");
  const ReportFiles files = write_run_report(run.dir());
  EXPECT_TRUE(any_contains(files.messages, "metrics.jsonl not found"));
}

TEST(RunReport, NotARunDirectoryOrNoSnapshotIsAClearError) {
  const auto empty =
      fs::temp_directory_path() / ("freefloat-report-empty-" + std::to_string(::getpid()));
  fs::create_directories(empty);
  try {
    write_run_report(empty.string());
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("has no config.yaml"));
  }
  fs::remove_all(empty);
  RunFixture run("nosnap", "reach", 4, 10);
  fs::remove(run.path() / "snapshots" / "latest");
  try {
    write_run_report(run.dir());
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("has no snapshot yet"));
  }
}

TEST(RunReport, BadOptionsAreRefused) {
  RunFixture run("badopts", "reach", 4, 10);
  ReportOptions o;
  o.moving_average = 0;
  EXPECT_THROW(write_run_report(run.dir(), "", o), std::invalid_argument);
  o = {};
  o.trace_episode = -2;
  EXPECT_THROW(write_run_report(run.dir(), "", o), std::invalid_argument);
  // An index past the suite falls back to episode 0 with a note.
  o = {};
  o.trace_episode = 99;
  const auto files = write_run_report(run.dir(), "", o);
  EXPECT_TRUE(any_contains(files.messages, "trace episode 99 is outside the suite"));
}

TEST(SnapshotReport, GoesToReportsPolicyNAndReusesTheGivenEvaluation) {
  RunFixture run("snapshot", "random-target", 8, 10);
  const policy::Policy policy(run.snapshot());
  evaluator::SuiteOptions suite;
  suite.episodes = 9;
  suite.seed = run.config().evaluation.seed;
  const auto eval = evaluator::evaluate(policy, run.config().scenario, suite);
  const ReportFiles files = write_snapshot_report(run.dir(), run.snapshot(), eval);
  EXPECT_EQ(files.html, (run.path() / "reports" / "policy-3.html").string());
  const auto f = read_json(files.json);
  EXPECT_EQ(f["kind"], "snapshot");
  EXPECT_EQ(f["evaluation"]["episodes"], 9);
  // Success by region: random targets, so a 3 x 3 grid holding every episode.
  EXPECT_FALSE(f["regions"]["fixed_target"].get<bool>());
  ASSERT_EQ(f["regions"]["cells"].size(), 9u);
  int total = 0;
  for (const auto& c : f["regions"]["cells"]) total += c["episodes"].get<int>();
  EXPECT_EQ(total, 9);
  EXPECT_EQ(f["regions"]["points"].size(), 9u);
}

TEST(EvaluationReport, HasNoTrainingSectionAndEscapesMarkup) {
  RunFixture run("evalreport", "reach", 0, 10);
  const policy::Policy policy(run.snapshot());
  evaluator::SuiteOptions suite;
  suite.episodes = 2;
  const auto eval = evaluator::evaluate(policy, run.config().scenario, suite);
  ReportOptions o;
  o.title = "A </script><b>title</b>";
  const auto out = (run.path() / "one.html").string();
  const ReportFiles files =
      write_evaluation_report(run.snapshot(), run.config().scenario, suite, eval, out, o);
  const std::string html = common::read_file(files.html);
  EXPECT_THAT(html, HasSubstr("<title>A &lt;/script&gt;&lt;b&gt;title&lt;/b&gt;</title>"));
  const auto f = inlined_figures(html);  // parses: the title inside the data did not end it
  EXPECT_EQ(f["title"], o.title);
  EXPECT_TRUE(f["training"].is_null());
  EXPECT_EQ(f["kind"], "evaluation");
}

}  // namespace
}  // namespace freefloat::report
