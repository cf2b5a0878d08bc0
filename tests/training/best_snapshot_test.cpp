// RUN_DIR/snapshots/best and best.json (training/run_files.hpp): the
// snapshot that ranked first on the run's own evaluation suite, kept by
// whoever evaluates (the single-process trainer here; the evaluator service
// in tests/services/cluster_test.cpp).
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <vector>

namespace freefloat::training {
namespace {

namespace fs = std::filesystem;

evaluator::EvalSummary figures(double success, double capture_avoid, double final_d) {
  evaluator::EvalSummary e;
  e.episodes = 20;
  e.success_rate = success;
  e.capture_avoid_rate = capture_avoid;
  e.final_d_mean = final_d;
  return e;
}

TEST(BestSnapshot, RanksBySuccessThenCaptureAvoidThenFinalDistance) {
  EXPECT_TRUE(ranks_above(figures(0.5, 0.0, 0.9), figures(0.4, 0.4, 0.1)));
  EXPECT_TRUE(ranks_above(figures(0.5, 0.3, 0.9), figures(0.5, 0.2, 0.1)));
  EXPECT_TRUE(ranks_above(figures(0.5, 0.2, 0.1), figures(0.5, 0.2, 0.2)));
  EXPECT_FALSE(
      ranks_above(figures(0.5, 0.2, 0.2), figures(0.5, 0.2, 0.2)));  // a tie keeps the earlier
  EXPECT_FALSE(ranks_above(figures(0.4, 1.0, 0.0), figures(0.5, 0.0, 9.0)));
}

// A real run's snapshots, and the best kept across a sequence of evaluations
// that rise, fall, tie and rise again.
class BestSnapshotRun : public ::testing::Test {
 protected:
  void SetUp() override {
    const TrainConfig c = parse_train_config(
        "scenario: reach3-fixed-base\nenvs: 2\nmax_env_steps: 1200\nlearning_starts: 300\n"
        "random_steps: 0\nupdates_per_env_step: 0.25\nscenario_overrides: {episode_steps: 100}\n"
        "learner: {hidden: [16, 16], batch_size: 64}\n"
        "evaluation: {every_env_steps: 400, episodes: 2}\n",
        "test.yaml");
    dir_ = ::testing::TempDir() + "/freefloat-best-snapshot-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    TrainerOptions hooks;
    hooks.progress = &progress_;
    train_single_process(c, dir_, hooks);
  }
  // The run's snapshot versions, oldest first (versions count publishes,
  // so they are not 1, 2, 3).
  std::vector<std::uint64_t> versions() const {
    std::vector<std::uint64_t> v;
    for (const auto& e : fs::directory_iterator(dir_ + "/eval")) {
      const std::string n = e.path().stem().string();  // policy-<N>
      v.push_back(std::stoull(n.substr(7)));
    }
    std::sort(v.begin(), v.end());
    return v;
  }
  // The i-th snapshot (1-based) of the run.
  policy::PolicySnapshot version(std::size_t i) const {
    return policy::load_snapshot(dir_ + "/snapshots/policy-" +
                                 std::to_string(versions().at(i - 1)) + ".pb");
  }
  std::uint64_t nth(std::size_t i) const { return versions().at(i - 1); }
  std::uint64_t best_file_version() const {
    return policy::load_snapshot(dir_ + "/snapshots/best").metadata.policy_version;
  }
  std::string dir_;
  std::ostringstream progress_;
};

TEST_F(BestSnapshotRun, TheTrainerKeepsTheBestOfItsOwnEvaluations) {
  // Three evaluations (400, 800, 1200 env steps); whichever ranked first is
  // snapshots/best, and best.json names it with its figures.
  std::uint64_t expected = 0;
  evaluator::EvalSummary best_eval;
  ASSERT_EQ(versions().size(), 3u);
  for (const std::uint64_t v : versions()) {
    const auto j = nlohmann::json::parse(
        common::read_file(dir_ + "/eval/policy-" + std::to_string(v) + ".json"));
    const auto e = figures(j.at("success_rate"), j.at("capture_avoid_rate"), j.at("final_d_mean"));
    if (expected == 0 || ranks_above(e, best_eval)) {
      expected = v;
      best_eval = e;
    }
  }
  ASSERT_EQ(best_file_version(), expected);
  const auto record = read_best_record(dir_);
  ASSERT_TRUE(record.has_value());
  EXPECT_EQ(record->policy_version, expected);
  EXPECT_EQ(record->eval.episodes, 2);
  EXPECT_DOUBLE_EQ(record->eval.final_d_mean, best_eval.final_d_mean);
  EXPECT_THAT(progress_.str(),
              ::testing::HasSubstr("[train] best snapshot: " + dir_ + "/snapshots/best (version " +
                                   std::to_string(expected)));
}

TEST_F(BestSnapshotRun, ARisingFallingAndTiedSequenceKeepsTheFirstOfTheHighest) {
  fs::remove(dir_ + "/best.json");
  auto u = update_best_snapshot(dir_, version(1), figures(0.2, 0.0, 0.5));
  EXPECT_TRUE(u.is_best);
  u = update_best_snapshot(dir_, version(2), figures(0.1, 0.0, 0.1));
  EXPECT_FALSE(u.is_best);
  EXPECT_EQ(u.best_version, nth(1));
  EXPECT_EQ(best_file_version(), nth(1));
  u = update_best_snapshot(dir_, version(2), figures(0.2, 0.0, 0.5));  // a tie
  EXPECT_FALSE(u.is_best);
  u = update_best_snapshot(dir_, version(3), figures(0.2, 0.0, 0.4));
  EXPECT_TRUE(u.is_best);
  EXPECT_EQ(u.best_version, nth(3));
  EXPECT_EQ(best_file_version(), nth(3));
  EXPECT_TRUE(u.replaced_invalid.empty());
}

TEST_F(BestSnapshotRun, AnUnreadableRecordIsReplacedAndSaysWhy) {
  common::write_file_atomically(dir_ + "/best.json", "{\"policy_version\": 2, \"succ");
  EXPECT_THAT([&] { read_best_record(dir_); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  ::testing::HasSubstr(dir_ + "/best.json is unreadable")));
  EXPECT_THAT(describe_best(dir_), ::testing::HasSubstr("unknown: "));
  const auto u = update_best_snapshot(dir_, version(2), figures(0.0, 0.0, 3.0));
  EXPECT_TRUE(u.is_best);
  EXPECT_THAT(u.replaced_invalid, ::testing::HasSubstr("best.json is unreadable"));
  EXPECT_EQ(best_file_version(), nth(2));
  EXPECT_EQ(read_best_record(dir_)->policy_version, nth(2));
}

TEST(RunFiles, FirstSuccessfulEvaluationSkipsFailuresOtherEventsAndTornLines) {
  const fs::path dir =
      fs::temp_directory_path() / ("ff-first-success-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EXPECT_FALSE(first_successful_evaluation(dir.string()).has_value());  // no metrics.jsonl
  const std::string lines =
      evaluation_jsonl(1, 1000, 10, 1.0, figures(0.0, 0.0, 0.5)) + "\n" +
      R"({"event":"update","env_steps":1500})" + "\n" + "{not json\n" +
      R"({"event":"evaluation","env_steps":"2000","eval":{"success_rate":0.5}})" + "\n" +
      evaluation_jsonl(3, 3000, 30, 3.0, figures(0.2, 0.0, 0.1)) + "\n" +
      evaluation_jsonl(4, 4000, 40, 4.0, figures(0.9, 0.0, 0.1)) + "\n";
  common::write_file_atomically((dir / "metrics.jsonl").string(), lines);
  EXPECT_EQ(first_successful_evaluation(dir.string()), 3000);
  common::write_file_atomically((dir / "metrics.jsonl").string(),
                                evaluation_jsonl(1, 1000, 10, 1.0, figures(0.0, 0.0, 0.5)) + "\n");
  EXPECT_FALSE(first_successful_evaluation(dir.string()).has_value());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace freefloat::training
