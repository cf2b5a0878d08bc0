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
#include <string>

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

}  // namespace
}  // namespace freefloat::report
