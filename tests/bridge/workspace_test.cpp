// The Cartesian limits of the safety layer (bridge/workspace.hpp): keep-out
// boxes and the robots' separation, read from the testbed file and checked
// on every planned sample of both robots.
#include "freefloat/bridge/workspace.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/random.hpp"

#include "bridge_test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace fb = freefloat::bridge;
using fb::JointVector;
using ::testing::HasSubstr;

namespace {

using fb::testing::kin;
using fb::testing::testbed;

fb::JointTrajectory holding(const JointVector& q, std::size_t samples = 3) {
  fb::JointTrajectory t;
  t.position.assign(samples, q);
  t.velocity.assign(samples, JointVector::Zero());
  t.acceleration.assign(samples, JointVector::Zero());
  return t;
}

fb::TestbedConfig parse(const std::string& extra) {
  return fb::parse_testbed_config(freefloat::common::ConfigMap::parse(
      "robot_a_base: {xyz: [-0.3, 0, 0.6]}\nrobot_b_base: {xyz: [2.4, 0, 0.6], rpy_deg: [0, 0, "
      "180]}\n" +
          extra,
      "testbed.yaml"));
}

TEST(Workspace, TheTestbedFileReadsKeepOutBoxesAndTheSeparation) {
  EXPECT_EQ(testbed().keep_out.size(), 1u);
  EXPECT_EQ(testbed().keep_out[0].name, "floor");
  EXPECT_GT(testbed().min_separation_m, 0.0);
  const fb::TestbedConfig t = parse(
      "keep_out:\n  - {name: table, min: [0, -1, 0], max: [1, 1, 0.8]}\nmin_separation_m: 0.2\n");
  ASSERT_EQ(t.keep_out.size(), 1u);
  EXPECT_TRUE(t.keep_out[0].contains(Eigen::Vector3d(0.5, 0, 0.4)));
  EXPECT_FALSE(t.keep_out[0].contains(Eigen::Vector3d(0.5, 0, 0.9)));
  EXPECT_DOUBLE_EQ(t.min_separation_m, 0.2);
  const auto refused = [](const std::string& text, const std::string& why) {
    try {
      parse(text);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const freefloat::common::ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(why)) << text;
    }
  };
  refused("keep_out:\n  - {name: t, min: [0, 0, 0], max: [1, -1, 1]}\n", "min < max");
  refused("keep_out:\n  - {name: t, min: [0, 0], max: [1, 1, 1]}\n", "min");
  refused("keep_out:\n  - {min: [0, 0, 0], max: [1, 1, 1]}\n", "name");
  refused("keep_out:\n  - {name: t, min: [0, 0, 0], max: [1, 1, 1], colour: red}\n", "colour");
  refused("min_separation_m: -0.1\n", "min_separation_m");
}

TEST(Workspace, RobotPointsFollowTheChainIntoTheInertialFrame) {
  const JointVector q = testbed().home_A;
  const fb::RobotPoints p = fb::robot_points(kin(), testbed().T_A, testbed().tool_A, q);
  const Eigen::Isometry3d flange = testbed().T_A * kin().forward(q);
  EXPECT_LT((p.at[2] - flange.translation()).norm(), 1e-12);
  EXPECT_LT((p.at[3] - (flange * testbed().tool_A).translation()).norm(), 1e-12);
  EXPECT_NEAR((p.at[3] - p.at[2]).norm(), testbed().tool_A.translation().norm(), 1e-12);
  // The elbow sits below the wrist, both above the pedestal-mounted base.
  EXPECT_GT(p.at[0].z(), testbed().T_A.translation().z());
  EXPECT_GT(p.at[1].z(), p.at[0].z() - 1e-9);
}

TEST(Workspace, AKeepOutBoxOrTooCloseRobotsAreRefusedNamingPointAndSample) {
  fb::TestbedConfig t = testbed();
  const JointVector qa = t.home_A, qb = t.home_B;
  const fb::RobotPoints pa = fb::robot_points(kin(), t.T_A, t.tool_A, qa);
  const fb::WorkspaceCheck ok = fb::check_workspace(t, kin(), kin(), holding(qa), holding(qb));
  EXPECT_EQ(ok.samples, 3u);
  const fb::RobotPoints pb = fb::robot_points(kin(), t.T_B, t.tool_B, qb);
  double closest = 1e9;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) closest = std::min(closest, (pa.at[i] - pb.at[j]).norm());
  EXPECT_NEAR(ok.min_separation_m, closest, 1e-12);

  // A box around robot A's wrist, entered from the second sample on.
  t.keep_out.push_back({"fixture", pa.at[1].array() - 0.01, pa.at[1].array() + 0.01});
  fb::JointTrajectory a = holding(qa);
  a.position[0][1] += 0.2;  // sample 0 elsewhere
  try {
    fb::check_workspace(t, kin(), kin(), a, holding(qb));
    ADD_FAILURE() << "the wrist inside 'fixture' was accepted";
  } catch (const fb::SafetyError& e) {
    EXPECT_THAT(e.what(), HasSubstr("robot A's wrist"));
    EXPECT_THAT(e.what(), HasSubstr("'fixture'"));
    EXPECT_THAT(e.what(), HasSubstr("sample 1"));
  }
  t.keep_out.pop_back();

  t.min_separation_m = closest + 0.01;
  try {
    fb::check_workspace(t, kin(), kin(), holding(qa), holding(qb));
    ADD_FAILURE() << "robots closer than min_separation_m were accepted";
  } catch (const fb::SafetyError& e) {
    EXPECT_THAT(e.what(), HasSubstr("below min_separation_m"));
    EXPECT_THAT(e.what(), HasSubstr("robot A's"));
    EXPECT_THAT(e.what(), HasSubstr("robot B's"));
  }
  t.min_separation_m = closest - 0.01;
  EXPECT_NO_THROW(fb::check_workspace(t, kin(), kin(), holding(qa), holding(qb)));
}

// Property: over random configurations and random boxes, a trajectory is
// refused exactly when some checked point of some sample lies in some box.
TEST(Workspace, RefusesExactlyTheTrajectoriesThatEnterABox) {
  freefloat::common::Rng rng(7);
  const fb::RobotModel& m = kin().model();
  int refused = 0, passed = 0;
  for (int trial = 0; trial < 200; ++trial) {
    fb::TestbedConfig t = testbed();
    t.keep_out.clear();
    t.min_separation_m = 0.0;
    const Eigen::Vector3d centre(rng.uniform(-0.5, 2.5), rng.uniform(-1.5, 1.5),
                                 rng.uniform(0.0, 2.5));
    const double half = rng.uniform(0.05, 0.6);
    t.keep_out.push_back({"box", centre.array() - half, centre.array() + half});
    fb::JointTrajectory a, b;
    bool inside = false;
    for (int k = 0; k < 4; ++k) {
      JointVector qa, qb;
      for (int j = 0; j < fb::kRobotJoints; ++j) {
        qa[j] = rng.uniform(m.limits.lower[j], m.limits.upper[j]);
        qb[j] = rng.uniform(m.limits.lower[j], m.limits.upper[j]);
      }
      a.position.push_back(qa);
      b.position.push_back(qb);
      for (const auto& p : {fb::robot_points(kin(), t.T_A, t.tool_A, qa),
                            fb::robot_points(kin(), t.T_B, t.tool_B, qb)}) {
        for (const auto& x : p.at) inside = inside || t.keep_out[0].contains(x);
      }
    }
    bool threw = false;
    try {
      fb::check_workspace(t, kin(), kin(), a, b);
    } catch (const fb::SafetyError&) {
      threw = true;
    }
    EXPECT_EQ(threw, inside) << "trial " << trial;
    (threw ? refused : passed) += 1;
  }
  EXPECT_GT(refused, 10);  // both outcomes were exercised
  EXPECT_GT(passed, 10);
}

}  // namespace
