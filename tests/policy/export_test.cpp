#include "freefloat/policy/export.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/random_policy.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/proto/onnx_subset.pb.h"
#include "test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

namespace freefloat::policy {
namespace {

using testing::read_floats;
using testing::ScratchDir;
using testing::write_floats;

// Observations wide enough that some exceed the normaliser's clip.
Eigen::MatrixXf random_observations(int dim, int count, std::uint64_t seed) {
  common::Rng rng(seed);
  Eigen::MatrixXf obs(dim, count);
  for (Eigen::Index i = 0; i < obs.size(); ++i)
    obs.data()[i] = static_cast<float>(rng.normal(0, 6));
  return obs;
}

Eigen::MatrixXf cpp_torques(const PolicySnapshot& s, const Eigen::MatrixXf& obs) {
  const Policy policy(s);
  auto ws = policy.make_workspace(1);
  Eigen::MatrixXf out(policy.action_size(), obs.cols());
  Eigen::VectorXf tau(policy.action_size());
  for (Eigen::Index c = 0; c < obs.cols(); ++c) {
    policy.torques(obs.col(c), tau, ws);
    out.col(c) = tau;
  }
  return out;
}

int run(const std::string& command) { return std::system(command.c_str()); }

// Damps each action with a gain on one observation element; random_observations
// (stddev 6) then saturate some actions and leave others inside [-1, 1].
void add_rate_feedback(PolicySnapshot& s) {
  const int act = s.network.output_size();
  s.rate_feedback.gain.resize(act);
  s.rate_feedback.observation_index.clear();
  for (int k = 0; k < act; ++k) {
    // Action k reads the element torque k - 1 lands on when a caller passes
    // one buffer for obs and torques (the C test checks that still works).
    s.rate_feedback.observation_index.push_back(k == 0 ? act : k - 1);
    s.rate_feedback.gain(k) = 0.02f * static_cast<float>(k * k);
  }
}

TEST(OnnxExport, GraphHasTheDocumentedShape) {
  RandomPolicyOptions o;
  o.hidden = {16, 8};
  const std::string bytes = export_onnx(make_random_snapshot(o));
  onnx_subset::ModelProto model;
  ASSERT_TRUE(model.ParseFromString(bytes));
  EXPECT_EQ(model.ir_version(), 7);
  ASSERT_EQ(model.opset_import_size(), 1);
  EXPECT_EQ(model.opset_import(0).version(), 13);
  std::vector<std::string> ops;
  for (const auto& n : model.graph().node()) ops.push_back(n.op_type());
  EXPECT_THAT(ops, ::testing::ElementsAre("Sub", "Div", "Add", "Relu", "Sub", "Relu", "Sub", "Sub",
                                          "Gemm", "Relu", "Gemm", "Relu", "Gemm", "Tanh", "Mul"));
  EXPECT_EQ(model.graph().input(0).name(), "obs");
  EXPECT_EQ(model.graph().output(0).name(), "torques");

  PolicySnapshot damped = make_random_snapshot(o);
  add_rate_feedback(damped);
  ASSERT_TRUE(model.ParseFromString(export_onnx(damped)));
  ops.clear();
  for (const auto& n : model.graph().node()) ops.push_back(n.op_type());
  EXPECT_THAT(
      ops, ::testing::ElementsAre("Sub", "Div", "Add", "Relu", "Sub", "Relu", "Sub", "Sub", "Gemm",
                                  "Relu", "Gemm", "Relu", "Gemm", "Tanh", "MatMul", "Sub", "Add",
                                  "Relu", "Sub", "Relu", "Sub", "Sub", "Mul"));
}

struct OnnxCase {
  std::vector<int> hidden;
  bool normalizer;
  bool rate_feedback = false;
};

class OnnxExportMatches : public ::testing::TestWithParam<OnnxCase> {};

TEST_P(OnnxExportMatches, CheckerAndOpenCvAgreeWithCpp) {
  if (run("/usr/bin/python3 -c 'import onnx, cv2, numpy' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "needs /usr/bin/python3 with onnx, cv2 and numpy (Debian python3-onnx "
                    "python3-opencv python3-numpy; scripts/install-deps.sh installs them)";
  }
  ScratchDir dir;
  RandomPolicyOptions o;
  o.hidden = GetParam().hidden;
  o.normalizer = GetParam().normalizer;
  o.seed = 5;
  o.torque_limit = 3.0f;
  PolicySnapshot s = make_random_snapshot(o);
  if (GetParam().rate_feedback) add_rate_feedback(s);
  const Eigen::MatrixXf obs = random_observations(32, 64, 9);
  // obs is column-major 32 x 64 = row-major 64 x 32, the ONNX input layout.
  write_floats(dir.file("obs.f32"), obs.data(), static_cast<std::size_t>(obs.size()));
  std::ofstream(dir.file("policy.onnx"), std::ios::binary) << export_onnx(s);
  const std::string cmd = "/usr/bin/python3 " FREEFLOAT_SOURCE_DIR "/tests/policy/onnx_eval.py " +
                          dir.file("policy.onnx") + " " + dir.file("obs.f32") + " 64 32 " +
                          dir.file("out.f32");
  ASSERT_EQ(run(cmd), 0) << cmd;
  const Eigen::MatrixXf onnx_out = read_floats(dir.file("out.f32"), 6, 64);
  const Eigen::MatrixXf expected = cpp_torques(s, obs);
  EXPECT_LT((onnx_out - expected).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_GT(expected.cwiseAbs().maxCoeff(), 0.1f);  // not a trivially zero output
}

INSTANTIATE_TEST_SUITE_P(Sizes, OnnxExportMatches,
                         ::testing::Values(OnnxCase{{400, 300}, true}, OnnxCase{{17}, false},
                                           OnnxCase{{33, 9}, true, true}));

TEST(CExport, RejectsABadPrefix) {
  EXPECT_THROW(export_c_header(make_random_snapshot({}), "9lives"), std::invalid_argument);
  EXPECT_THROW(export_c_header(make_random_snapshot({}), "my-policy"), std::invalid_argument);
}

class CExportMatches : public ::testing::TestWithParam<bool> {};  // with rate feedback?

TEST_P(CExportMatches, CompilesAsC99AndMatchesCpp) {
  if (run("command -v cc >/dev/null 2>&1") != 0) GTEST_SKIP() << "no C compiler `cc` on PATH";
  ScratchDir dir;
  RandomPolicyOptions o;
  o.seed = 21;
  PolicySnapshot s = make_random_snapshot(o);
  if (GetParam()) add_rate_feedback(s);
  s.torque_limits << 6, 6, 6, 3, 3, 3;
  s.metadata.observation_names[0] = "comment breaker */ #define";
  std::ofstream(dir.file("reach_policy.h")) << export_c_header(s, "reach_policy");
  std::ofstream(dir.file("main.c")) << R"(#include <stdio.h>
#include <stdlib.h>
#include "reach_policy.h"
/* usage: prog OBS.f32 COUNT OUT.f32; the last line prints the non-finite check's status */
int main(int argc, char** argv) {
  float obs[REACH_POLICY_OBSERVATION_SIZE], tau[REACH_POLICY_ACTION_SIZE];
  float shared[REACH_POLICY_OBSERVATION_SIZE];
  FILE* in; FILE* out; long n, k; int status, i;
  if (argc != 4) return 2;
  in = fopen(argv[1], "rb"); out = fopen(argv[3], "wb");
  if (!in || !out) return 3;
  n = atol(argv[2]);
  for (k = 0; k < n; ++k) {
    if (fread(obs, sizeof obs, 1, in) != 1) return 4;
    if (reach_policy_forward(obs, tau) != 0) return 5;
    /* One buffer for observation and torques gives the same torques. */
    for (i = 0; i < REACH_POLICY_OBSERVATION_SIZE; ++i) shared[i] = obs[i];
    if (reach_policy_forward(shared, shared) != 0) return 5;
    for (i = 0; i < REACH_POLICY_ACTION_SIZE; ++i) if (shared[i] != tau[i]) return 7;
    fwrite(tau, sizeof tau, 1, out);
  }
  obs[3] = (float)NAN;
  status = reach_policy_forward(obs, tau);
  printf("%d %g\n", status, (double)tau[0]);
  fclose(in); fclose(out);
  return status == -1 && tau[0] == 0.0f ? 0 : 6;
}
)";
  const std::string exe = dir.file("prog");
  const std::string compile = "cc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -o " + exe + " " +
                              dir.file("main.c") + " -I" + dir.file("") + " -lm";
  ASSERT_EQ(run(compile), 0) << compile;
  const Eigen::MatrixXf obs = random_observations(32, 100, 4);
  write_floats(dir.file("obs.f32"), obs.data(), static_cast<std::size_t>(obs.size()));
  const std::string cmd =
      exe + " " + dir.file("obs.f32") + " 100 " + dir.file("out.f32") + " >/dev/null";
  ASSERT_EQ(run(cmd), 0) << cmd;
  const Eigen::MatrixXf c_out = read_floats(dir.file("out.f32"), 6, 100);
  const Eigen::MatrixXf expected = cpp_torques(s, obs);
  EXPECT_LT((c_out - expected).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_GT(expected.cwiseAbs().maxCoeff(), 0.1f);
  if (GetParam()) {  // the feedback saturated some torques: the clamp was exercised
    EXPECT_GT((expected.row(5).array().abs() == 3.0f).count(), 0);
  }
}

INSTANTIATE_TEST_SUITE_P(RateFeedback, CExportMatches, ::testing::Bool());

// A policy that decides every 4 control steps: the header has _decide and
// _control instead of _forward, and a loop over them gives the Controller's
// torques step for step.
TEST(CExport, AHeldDecisionPolicyGetsDecideAndControlThatMatchTheController) {
  if (run("command -v cc >/dev/null 2>&1") != 0) GTEST_SKIP() << "no C compiler `cc` on PATH";
  ScratchDir dir;
  RandomPolicyOptions o;
  o.seed = 23;
  PolicySnapshot s = make_random_snapshot(o);
  add_rate_feedback(s);
  s.decision_interval = 4;
  const std::string header = export_c_header(s, "held");
  EXPECT_THAT(header, ::testing::HasSubstr("#define HELD_DECISION_INTERVAL 4"));
  EXPECT_THAT(header, ::testing::Not(::testing::HasSubstr("held_forward")));
  std::ofstream(dir.file("held.h")) << header;
  std::ofstream(dir.file("main.c")) << R"(#include <stdio.h>
#include <stdlib.h>
#include "held.h"
int main(int argc, char** argv) {
  float obs[HELD_OBSERVATION_SIZE], decision[HELD_ACTION_SIZE], tau[HELD_ACTION_SIZE];
  FILE* in; FILE* out; long n, k;
  if (argc != 4) return 2;
  in = fopen(argv[1], "rb"); out = fopen(argv[3], "wb");
  if (!in || !out) return 3;
  n = atol(argv[2]);
  for (k = 0; k < n; ++k) {
    if (fread(obs, sizeof obs, 1, in) != 1) return 4;
    if (k % HELD_DECISION_INTERVAL == 0 && held_decide(obs, decision) != 0) return 5;
    held_control(obs, decision, tau);
    fwrite(tau, sizeof tau, 1, out);
  }
  fclose(in); fclose(out);
  return 0;
}
)";
  const std::string exe = dir.file("prog");
  const std::string compile = "cc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -o " + exe + " " +
                              dir.file("main.c") + " -I" + dir.file("") + " -lm";
  ASSERT_EQ(run(compile), 0) << compile;
  const Eigen::MatrixXf obs = random_observations(32, 40, 8);
  write_floats(dir.file("obs.f32"), obs.data(), static_cast<std::size_t>(obs.size()));
  const std::string cmd = exe + " " + dir.file("obs.f32") + " 40 " + dir.file("out.f32");
  ASSERT_EQ(run(cmd), 0) << cmd;
  const Eigen::MatrixXf c_out = read_floats(dir.file("out.f32"), 6, 40);
  const Policy policy(s);
  auto ws = policy.make_workspace(1);
  Controller controller(policy);
  controller.reset();
  Eigen::MatrixXf expected(6, 40);
  Eigen::VectorXf tau(6);
  for (Eigen::Index c = 0; c < obs.cols(); ++c) {
    controller.torques(obs.col(c), tau, ws);
    expected.col(c) = tau;
  }
  EXPECT_LT((c_out - expected).cwiseAbs().maxCoeff(), 1e-4f);
  // Holding mattered: the every-step policy gives other torques.
  EXPECT_GT((cpp_torques(s, obs) - expected).cwiseAbs().maxCoeff(), 0.1f);
}

TEST(OnnxExport, RefusesAPolicyThatHoldsItsDecisions) {
  PolicySnapshot s = make_random_snapshot({});
  s.decision_interval = 3;
  EXPECT_THAT([&] { export_onnx(s); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr(
                  "decides every 3 control steps and holds its decision in between")));
}

}  // namespace
}  // namespace freefloat::policy
