// The policy subcommands of the freefloat binary, end to end.
#include "freefloat/policy/snapshot.hpp"

#include "test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <sstream>

namespace freefloat::policy {
namespace {

using ::testing::HasSubstr;
using testing::ScratchDir;
using testing::slurp;

int run(const std::string& args, const std::string& out_file) {
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " " + args + " >" + out_file + " 2>&1";
  return std::system(cmd.c_str());
}

TEST(PolicyCli, RandomInfoAndExport) {
  ScratchDir dir;
  const std::string log = dir.file("log.txt");
  const std::string pb = dir.file("p.pb");
  ASSERT_EQ(run("policy-random --out " + pb + " --obs-dim 43 --hidden 20,10 --seed 3", log), 0)
      << slurp(log);
  const PolicySnapshot s = load_snapshot(pb);
  EXPECT_EQ(s.network.input_size(), 43);
  EXPECT_EQ(s.network.layers[0].weight.rows(), 20);

  ASSERT_EQ(run("policy-info --policy " + pb + " --json", log), 0) << slurp(log);
  const nlohmann::json info = nlohmann::json::parse(slurp(log));
  EXPECT_EQ(info["parameters"], 43 * 20 + 20 + 20 * 10 + 10 + 10 * 6 + 6);
  EXPECT_EQ(info["observation_names"].size(), 43u);
  EXPECT_EQ(info["format_version"], 1);
  EXPECT_TRUE(info["rate_feedback"].is_null());

  // A snapshot with rate feedback: format 2, the feedback listed by name.
  PolicySnapshot damped = s;
  damped.metadata.observation_names[9] = "dq4";
  damped.rate_feedback.observation_index = {0, 0, 0, 9, 0, 0};
  damped.rate_feedback.gain = Eigen::VectorXf::Zero(6);
  damped.rate_feedback.gain(3) = 0.25f;
  save_snapshot(damped, dir.file("damped.pb"));
  ASSERT_EQ(run("policy-info --policy " + dir.file("damped.pb") + " --json", log), 0) << slurp(log);
  const nlohmann::json damped_info = nlohmann::json::parse(slurp(log));
  EXPECT_EQ(damped_info["format_version"], 2);
  ASSERT_EQ(damped_info["rate_feedback"].size(), 6u);
  EXPECT_EQ(damped_info["rate_feedback"][3]["observation_name"], "dq4");
  EXPECT_FLOAT_EQ(damped_info["rate_feedback"][3]["gain"].get<float>(), 0.25f);
  ASSERT_EQ(run("policy-info --policy " + dir.file("damped.pb"), log), 0) << slurp(log);
  EXPECT_THAT(slurp(log), HasSubstr("u4-=0.25*dq4"));

  ASSERT_EQ(run("export --policy " + pb + " --format onnx --out " + dir.file("p.onnx"), log), 0)
      << slurp(log);
  EXPECT_GT(slurp(dir.file("p.onnx")).size(), 1000u);
  ASSERT_EQ(
      run("export --policy " + pb + " --format c --prefix arm --out " + dir.file("arm.h"), log), 0)
      << slurp(log);
  EXPECT_THAT(slurp(dir.file("arm.h")), HasSubstr("static inline int arm_forward("));

  // Errors are one clear line and exit status 1.
  EXPECT_NE(run("policy-info --policy " + dir.file("p.onnx"), log), 0);
  EXPECT_THAT(slurp(log), HasSubstr("freefloat: error: "));
  EXPECT_THAT(slurp(log), HasSubstr("not a freefloat policy snapshot"));
}

TEST(PolicyCli, BenchPrintsJsonLines) {
  ScratchDir dir;
  const std::string log = dir.file("bench.txt");
  ASSERT_EQ(run("bench policy --obs-dim 8 --act-dim 2 --hidden 16 --batch 4 --seconds 0.05", log),
            0)
      << slurp(log);
  std::istringstream lines(slurp(log));
  std::string line;
  std::vector<std::string> cases;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    EXPECT_EQ(j["bench"], "policy");
    cases.push_back(j["case"]);
    if (j["case"] == "single") {
      EXPECT_GT(j["median_us"].get<double>(), 0.0);
      EXPECT_GE(j["p99_us"].get<double>(), j["median_us"].get<double>());
    } else {
      EXPECT_GT(j["obs_per_s"].get<double>(), 0.0);
    }
  }
  EXPECT_THAT(cases, ::testing::ElementsAre("single", "batch", "batch_as_single_calls"));
  EXPECT_NE(run("bench policy --hidden 4,x --seconds 0.01", log), 0);
  EXPECT_THAT(slurp(log), HasSubstr("\"x\" is not a layer size"));
}

}  // namespace
}  // namespace freefloat::policy
