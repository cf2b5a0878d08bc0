// The commands end to end through the binary: `freefloat reproduce` on a
// tiny budget (a real local-cluster training run), `freefloat report` on the
// run it leaves, `freefloat evaluate --report`.
#include "freefloat/common/atomic_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::report {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

int run(const std::string& args, const fs::path& log) {
  const std::string cmd =
      std::string(FREEFLOAT_BINARY) + " " + args + " > '" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(Cli, ReproduceOnATinyBudgetThenReportAndEvaluateReport) {
  const fs::path root =
      fs::temp_directory_path() / ("freefloat-reproduce-cli-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const fs::path log = root / "reproduce.log";
  ASSERT_EQ(run("reproduce --cases s5.3.1-reach --budget-minutes 0.15 --eval-episodes 3 "
                "--run-root '" +
                    root.string() + "'",
                log),
            0)
      << common::read_file(log.string());
  const auto results = nlohmann::json::parse(common::read_file((root / "results.json").string()));
  ASSERT_EQ(results["cases"].size(), 1u);
  const auto& row = results["cases"][0];
  EXPECT_TRUE(row["ok"].get<bool>()) << row.dump();
  EXPECT_EQ(row["ours"]["eval_episodes"], 3);
  EXPECT_GT(row["ours"]["env_steps"].get<long long>(), 0);
  EXPECT_GT(row["ours"]["min_d"].get<double>(), 0.0);
  EXPECT_LT(row["ours"]["wall_seconds"].get<double>(), 120.0);
  EXPECT_EQ(row["dissertation"]["min_d"], 0.0513);
  // The run's best snapshot, scored on a suite of its own (the run's
  // evaluator scores at least the final snapshot, so there is one).
  const auto& best = row["ours"]["best_snapshot"];
  ASSERT_TRUE(best.is_object()) << row.dump();
  EXPECT_EQ(best["suite_seed"], 424242);
  EXPECT_GE(best["success_pct"].get<double>(), 0.0);
  EXPECT_LE(best["success_pct"].get<double>(), 100.0);
  EXPECT_GT(best["final_d_mean"].get<double>(), 0.0);
  EXPECT_GT(best["policy_version"].get<int>(), 0);
  const fs::path run_dir = root / "s5.3.1-reach";
  EXPECT_TRUE(fs::exists(run_dir / "report.html"));
  EXPECT_THAT(common::read_file((root / "results.md").string()), HasSubstr("| s5.3.1-reach |"));

  // `freefloat report RUN_DIR --out FILE`
  const fs::path out = root / "again.html";
  ASSERT_EQ(run("report '" + run_dir.string() + "' --out '" + out.string() + "' --episodes 2",
                root / "report.log"),
            0)
      << common::read_file((root / "report.log").string());
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(root / "again.json"));

  // `freefloat evaluate ... --report FILE`
  const fs::path single = root / "single.html";
  ASSERT_EQ(run("evaluate --policy '" + (run_dir / "snapshots" / "latest").string() +
                    "' --episodes 2 --seed 4 --report '" + single.string() + "'",
                root / "evaluate.log"),
            0)
      << common::read_file((root / "evaluate.log").string());
  const auto f = nlohmann::json::parse(common::read_file((root / "single.json").string()));
  EXPECT_EQ(f["kind"], "evaluation");
  EXPECT_EQ(f["suite"]["seed"], 4);
  // A directory that is not a run: the CLI's error names the problem.
  EXPECT_EQ(run("report '" + root.string() + "'", root / "bad.log"), 1);
  EXPECT_THAT(common::read_file((root / "bad.log").string()), HasSubstr("has no config.yaml"));
  fs::remove_all(root);
}

TEST(Cli, BenchLearningScoresEverySeedsFinalAndBestSnapshotsOnOneFreshSuite) {
  const fs::path root =
      fs::temp_directory_path() / ("freefloat-bench-learning-" + std::to_string(::getpid()));
  fs::remove_all(root);
  const fs::path log = root.string() + ".log";
  const std::string config =
      std::string(FREEFLOAT_SOURCE_DIR) + "/configs/reach3-fixed-base-random-target.yaml";
  ASSERT_EQ(run("bench learning --case '" + config +
                    "' --single-process --max-env-steps 4000 --minutes 2 --seeds 2 "
                    "--first-seed 5 --episodes 3 --run-root '" +
                    root.string() + "'",
                log),
            0)
      << common::read_file(log.string());
  // stdout's JSON lines, among stderr's progress lines.
  std::istringstream lines(common::read_file(log.string()));
  std::vector<nlohmann::json> rows;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("{\"bench\"", 0) == 0) rows.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(rows.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    const auto& r = rows[static_cast<std::size_t>(k)];
    EXPECT_EQ(r["bench"], "learning");
    EXPECT_EQ(r["case"], "reach3-fixed-base-random-target");
    EXPECT_EQ(r["seed"], 5 + k);
    EXPECT_TRUE(r["ok"].get<bool>()) << r.dump();
    EXPECT_EQ(r["mode"], "single-process");
    EXPECT_EQ(r["suite_seed"], 424242);
    EXPECT_EQ(r["suite_episodes"], 3);
    EXPECT_GE(r["env_steps"].get<long long>(), 4000);
    EXPECT_LT(r["env_steps"].get<long long>(), 6000);
    EXPECT_GT(r["updates"].get<long long>(), 0);
    EXPECT_GE(r["final_success_pct"].get<double>(), 0.0);
    EXPECT_LE(r["final_success_pct"].get<double>(), 100.0);
    EXPECT_GT(r["final_final_d_mean_m"].get<double>(), 0.0);
    EXPECT_TRUE(fs::exists(root / ("seed-" + std::to_string(5 + k)) /
                           "reach3-fixed-base-random-target" / "snapshots" / "latest"));
  }
  EXPECT_NE(rows[0]["run_dir"], rows[1]["run_dir"]);
  const auto& s = rows[2];
  EXPECT_TRUE(s["summary"].get<bool>());
  EXPECT_EQ(s["runs"], 2);
  EXPECT_EQ(s["failed"], 0);
  const double f0 = rows[0]["final_success_pct"], f1 = rows[1]["final_success_pct"];
  EXPECT_DOUBLE_EQ(s["final_success_pct"]["mean"].get<double>(), (f0 + f1) / 2);
  EXPECT_DOUBLE_EQ(s["final_success_pct"]["min"].get<double>(), std::min(f0, f1));
  // A case that names nothing: a clear error, no run.
  EXPECT_EQ(run("bench learning --case s9.9-nothing --minutes 1", root.string() + ".bad"), 1);
  EXPECT_THAT(common::read_file(root.string() + ".bad"),
              HasSubstr("unknown reproduction case 's9.9-nothing'"));
  fs::remove_all(root);
  fs::remove(log);
  fs::remove(root.string() + ".bad");
}

}  // namespace
}  // namespace freefloat::report
