// Scenarios of spec §5: loading, validation, overrides, seeded draws, redraws.
#include "freefloat/envs/scenario.hpp"
#include "freefloat/common/config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "task_test_util.hpp"

namespace freefloat::envs {
namespace {

using test_support::kDeg;

const std::vector<std::string> kNames = {"reach3-fixed-base",
                                         "reach3",
                                         "reach",
                                         "obstacle",
                                         "random-target",
                                         "random-target-orientation",
                                         "random-joints",
                                         "random-joints-obstacle",
                                         "random-all"};

TEST(Scenario, AllNineBuiltinsLoad) {
  std::vector<std::string> builtin = builtin_scenario_names();
  std::sort(builtin.begin(), builtin.end());
  std::vector<std::string> expected = kNames;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(builtin, expected);
  for (const auto& name : kNames) {
    SCOPED_TRACE(name);
    const ScenarioConfig s = load_scenario(name);
    EXPECT_EQ(s.name, name);
    EXPECT_EQ(s.episode_steps, 400);
    EXPECT_EQ(s.noise.kind, NoiseKind::kNone);
  }
}

TEST(Scenario, ValuesOfSpecSection5) {
  const ScenarioConfig fixed = load_scenario("reach3-fixed-base");
  EXPECT_EQ(fixed.model, "ffsm3");
  EXPECT_TRUE(fixed.fixed_base);
  EXPECT_EQ(fixed.target_position[0].lo, 1.5);
  EXPECT_EQ(fixed.reward.k_d, 30.0);
  EXPECT_FALSE(fixed.reward.success_needs_orientation);

  const ScenarioConfig reach = load_scenario("reach");
  EXPECT_EQ(reach.model, "ffsm6");
  EXPECT_FALSE(reach.has_obstacle);
  EXPECT_TRUE(reach.joints.empty());
  EXPECT_NEAR(reach.target_orientation.w(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(reach.reward.d0, 0.15);
  EXPECT_NEAR(reach.reward.theta0, 15 * kDeg, 1e-12);

  const ScenarioConfig ob = load_scenario("obstacle");
  EXPECT_TRUE(ob.has_obstacle);
  EXPECT_EQ(ob.obstacle_position[0].lo, 1.5);
  EXPECT_EQ(ob.reward.p_ob, 0.5);
  EXPECT_EQ(ob.reward.d0, 0.2);
  EXPECT_NEAR(ob.reward.theta0, 30 * kDeg, 1e-12);

  const ScenarioConfig rj = load_scenario("random-joints");
  ASSERT_EQ(rj.joints.size(), 6u);
  EXPECT_NEAR(rj.joints[0].lo, 60 * kDeg, 1e-12);
  EXPECT_NEAR(rj.joints[0].hi, 120 * kDeg, 1e-12);
  EXPECT_NEAR(rj.joints[5].lo, -30 * kDeg, 1e-12);

  const ScenarioConfig all = load_scenario("random-all");
  EXPECT_EQ(all.target_position[0].lo, 1.6);
  EXPECT_EQ(all.target_position[0].hi, 2.1);
  EXPECT_EQ(all.obstacle_position[2].hi, 2.5);
}

TEST(Scenario, OverridesAreSwitches) {
  ScenarioConfig s = load_scenario("random-joints");
  apply_scenario_overrides(
      s,
      overrides_from_assignments({"model=ffsm6-heavy-coupling", "reward.p_j=0.005",
                                  "noise.kind=uniform", "terminate_on.obstacle_collision=true"}),
      "test");
  EXPECT_EQ(s.model, "ffsm6-heavy-coupling");
  EXPECT_EQ(s.reward.p_j, 0.005);
  EXPECT_EQ(s.reward.k_d, 0.1);  // untouched keys keep their values
  EXPECT_EQ(s.noise.kind, NoiseKind::kUniform);
  EXPECT_TRUE(s.terminate_on.obstacle_collision);
  EXPECT_NO_THROW(validate_scenario(s, scenario_model(s)));
  EXPECT_NEAR(scenario_model(s).base.mass, 425.0, 1e-9);

  apply_scenario_overrides(s, "obstacle: {enabled: false}\ntarget: {position: [1, 0, 1]}", "test");
  EXPECT_FALSE(s.has_obstacle);
  EXPECT_EQ(s.target_position[1].lo, 0.0);
  apply_scenario_overrides(s, "", "test");  // empty override: no change
  EXPECT_EQ(s.model, "ffsm6-heavy-coupling");
}

TEST(Scenario, BadInputIsAClearError) {
  ScenarioConfig s = load_scenario("reach");
  auto expect_error = [&](const std::string& yaml, const std::string& fragment) {
    ScenarioConfig copy = s;
    try {
      apply_scenario_overrides(copy, yaml, "override.yaml");
      ADD_FAILURE() << "no error for: " << yaml;
    } catch (const common::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("reward: {k_dd_typo: 1}", "k_dd_typo");
  expect_error("unknown_top: 1", "unknown_top");
  expect_error("target: {position_lo: [2, 0, 0], position_hi: [1, 0, 0]}", "lo <= hi");
  expect_error("joints: {lo_deg: [10, 0, 0, 0, 0, 0], hi_deg: [0, 0, 0, 0, 0, 0]}", "lo <= hi");
  expect_error("noise: {kind: pink}", "pink");
  expect_error("reward: {p_l: -1}", "p_l");
  expect_error("episode_steps: 0", "episode_steps");
  expect_error("target: {orientation: [0.5, 0, 0, 0]}", "unit quaternion");
  expect_error("target: {position: [1, 0, 1], position_lo: [0, 0, 0]}", "not both");
  // A joint-count mismatch is found against the model.
  ScenarioConfig three = s;
  apply_scenario_overrides(three, "joints: {q_deg: [0, 0, 0]}", "t");
  EXPECT_THROW(validate_scenario(three, scenario_model(three)), std::invalid_argument);
  EXPECT_THROW(load_scenario("no-such-scenario"), common::ConfigError);
  EXPECT_THROW(load_scenario("/nonexistent/dir/x.yaml"), common::ConfigError);
  EXPECT_THROW(overrides_from_assignments({"novalue"}), std::invalid_argument);
}

TEST(Scenario, LoadsFromAPath) {
  const std::string path = std::string(FREEFLOAT_SOURCE_DIR) + "/envs/scenarios/obstacle.yaml";
  const ScenarioConfig s = load_scenario(path);
  EXPECT_EQ(s.name, "obstacle");
  EXPECT_TRUE(s.has_obstacle);
}

TEST(ScenarioSampler, DrawsInsideRangesAndNeverInCollision) {
  for (const std::string name :
       {"random-target-orientation", "random-all", "random-joints-obstacle"}) {
    SCOPED_TRACE(name);
    const ScenarioConfig s = load_scenario(name);
    const ModelDescription model = scenario_model(s);
    ScenarioSampler sampler(s, model);
    std::vector<double> radii;
    for (const auto& l : model.links) radii.push_back(l.radius);
    InitialConditions ic;
    ArmState arm;
    for (std::uint64_t seed = 0; seed < 300; ++seed) {
      sampler.draw(seed, ic);
      ASSERT_EQ(ic.q.size(), model.joint_count());
      for (std::size_t j = 0; j < s.joints.size(); ++j) {
        EXPECT_GE(ic.q[static_cast<Eigen::Index>(j)], s.joints[j].lo);
        EXPECT_LE(ic.q[static_cast<Eigen::Index>(j)], s.joints[j].hi);
      }
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(ic.target.position[a], s.target_position[static_cast<std::size_t>(a)].lo);
        EXPECT_LE(ic.target.position[a], s.target_position[static_cast<std::size_t>(a)].hi);
        if (s.has_obstacle) {
          EXPECT_GE(ic.obstacle[a], s.obstacle_position[static_cast<std::size_t>(a)].lo);
          EXPECT_LE(ic.obstacle[a], s.obstacle_position[static_cast<std::size_t>(a)].hi);
        }
      }
      // Independent re-check of the start: no self-collision, base contact or obstacle.
      forward_kinematics(model, Pose{}, ic.q, arm);
      EXPECT_GE(min_self_distance(s.reward.self_measure, arm, radii.data()), s.reward.d_l);
      EXPECT_GE(min_base_clearance(arm, radii.data(), model.base.size), s.reward.base_margin);
      if (s.has_obstacle) {
        EXPECT_GE(min_obstacle_distance(s.reward.obstacle_measure, arm, radii.data(), ic.obstacle,
                                        s.obstacle_radius),
                  s.reward.d_ob);
      }
      // Orientation: base ⊗ rpy with each angle in [0°, 30°] -> within 3·30° of the base.
      EXPECT_LE(
          2.0 * std::acos(std::min(1.0, std::abs(ic.target.orientation.dot(s.target_orientation)))),
          90.0 * kDeg + 1e-9);
      EXPECT_NEAR(ic.target.orientation.norm(), 1.0, 1e-12);
    }
  }
}

TEST(ScenarioSampler, SameSeedSameDrawDifferentSeedDifferent) {
  const ScenarioConfig s = load_scenario("random-all");
  const ModelDescription model = scenario_model(s);
  ScenarioSampler a(s, model);
  ScenarioSampler b(s, model);
  InitialConditions x;
  InitialConditions y;
  a.draw(42, x);
  b.draw(7, y);
  b.draw(42, y);
  EXPECT_EQ(x.q, y.q);
  EXPECT_EQ(x.target.position, y.target.position);
  EXPECT_EQ(x.obstacle, y.obstacle);
  b.draw(43, y);
  EXPECT_NE(x.q, y.q);
  EXPECT_NE(x.obstacle, y.obstacle);
}

TEST(ScenarioSampler, RedrawsAndGivesUpWithAClearError) {
  // With the obstacle range overlapping the arm, some draws must be rejected.
  ScenarioConfig s = load_scenario("random-joints-obstacle");
  apply_scenario_overrides(
      s, "obstacle: {position_lo: [-0.3, -0.3, 0.5], position_hi: [0.6, 0.3, 2.5]}", "t");
  ScenarioSampler sampler(s, scenario_model(s));
  InitialConditions ic;
  int redraws = 0;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    sampler.draw(seed, ic);
    redraws += ic.redraws;
  }
  EXPECT_GT(redraws, 0);
  // An obstacle on link 1's CoM (which only yaws) can never give a valid start.
  apply_scenario_overrides(s, "obstacle: {position: [0, 0, 0.5]}\nmax_redraws: 20", "t");
  ScenarioSampler hopeless(s, scenario_model(s));
  try {
    hopeless.draw(1, ic);
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("random-joints-obstacle"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("21 consecutive"), std::string::npos) << e.what();
  }
}

// Training starts (ScenarioConfig::training_starts): with along = [1, 1] the
// reset puts the EE on a success pose of the drawn target, at rest; the
// targets are the scenario's own draws; evaluation_scenario turns it off.
// More in tests/task/reachability_test.cpp (TrainingStartsKeepTheTarget.*).
TEST(TrainingStarts, AlongOnePutsTheEndEffectorOnTheTargetPose) {
  ScenarioConfig s = load_scenario("random-target");
  const ModelDescription model = scenario_model(s);
  ScenarioSampler plain(s, model);
  apply_scenario_overrides(s, "training_starts: {toward_target: 1, along: [1, 1]}", "t");
  ScenarioSampler assisted(s, model);
  InitialConditions home;
  InitialConditions start;
  ArmState arm;
  int on_target = 0;
  constexpr int kDraws = 100;
  for (std::uint64_t seed = 0; seed < kDraws; ++seed) {
    plain.draw(seed, home);
    assisted.draw(seed, start);
    EXPECT_EQ(start.target.position, home.target.position);  // never redrawn
    EXPECT_EQ(home.q, JointVector::Zero(6));
    forward_kinematics(model, Pose{}, start.q, arm);
    const double d = (arm.ee.position - start.target.position).norm();
    const double theta = arm.ee.orientation.angularDistance(start.target.orientation);
    if (d < s.reward.d0 && theta < s.reward.theta0) ++on_target;
    for (int j = 0; j < 6; ++j) {
      EXPECT_GT(start.q[j], -3.1416);
      EXPECT_LE(start.q[j], 3.1416);
    }
  }
  // `freefloat reachability --scenario random-target`: 98 of 100 targets
  // admit a success pose (d < d0, ϑ < ϑ0) without collision; the solver must
  // find (nearly) all of them.
  EXPECT_GE(on_target, 95) << on_target << " of " << kDraws << " starts on a success pose";
}

TEST(TrainingStarts, AlphaSpreadsStartsBetweenHomeAndTheTarget) {
  ScenarioConfig s = load_scenario("random-target");
  apply_scenario_overrides(s, "training_starts: {toward_target: 0.5}", "t");
  ScenarioSampler sampler(s, scenario_model(s));
  InitialConditions ic;
  int at_home = 0;
  double largest = 0.0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    sampler.draw(seed, ic);
    if (ic.q.isZero()) ++at_home;
    largest = std::max(largest, ic.q.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(at_home, 70);  // ~100 of 200 keep the spec's home start
  EXPECT_LT(at_home, 130);
  EXPECT_GT(largest, 0.5);  // the others are spread out along the way
}

TEST(TrainingStarts, EvaluationScenarioTurnsThemOffAndBadValuesAreErrors) {
  ScenarioConfig s = load_scenario("random-target");
  apply_scenario_overrides(s, "training_starts: {toward_target: 0.7, along: [0.2, 0.9]}", "t");
  EXPECT_DOUBLE_EQ(s.training_starts.toward_target, 0.7);
  EXPECT_DOUBLE_EQ(s.training_starts.along.lo, 0.2);
  const ScenarioConfig e = evaluation_scenario(s);
  EXPECT_FALSE(e.training_starts.enabled());
  EXPECT_EQ(e.target_position[0].lo, s.target_position[0].lo);
  const auto message_of = [&](const std::string& yaml) {
    try {
      ScenarioConfig c = load_scenario("random-target");
      apply_scenario_overrides(c, yaml, "t");
      return std::string("no error");
    } catch (const std::exception& ex) {
      return std::string(ex.what());
    }
  };
  EXPECT_NE(message_of("training_starts: {toward_target: 1.5}").find("toward_target"),
            std::string::npos);
  EXPECT_NE(message_of("training_starts: {along: [0.9, 0.1]}").find("along"), std::string::npos);
  EXPECT_NE(message_of("training_starts: {along: [0, 2]}").find("along"), std::string::npos);
  EXPECT_NE(message_of("training_starts: {towards: 1}").find("towards"), std::string::npos);
}

// Training curriculum (ScenarioConfig::training_curriculum): the level scales
// each drawn angle toward its range's low end with the same random numbers, so
// level 1 is the scenario's own draw bit for bit, level 0 the base attitude,
// and a single drawn axis turns by exactly level x its full-range angle.
TEST(TrainingCurriculum, TheLevelScalesTheDrawnTargetAttitudeAndNothingElse) {
  ScenarioConfig plain = load_scenario("random-target-orientation");
  const ModelDescription model = scenario_model(plain);
  apply_scenario_overrides(plain, "target: {rpy_lo_deg: [0, 0, 0], rpy_hi_deg: [30, 0, 0]}", "t");
  ScenarioConfig staged = plain;
  apply_scenario_overrides(staged, "training_curriculum: {orientation_from: 0.25}", "t");
  ScenarioSampler full(plain, model);
  ScenarioSampler curriculum(staged, model);
  EXPECT_DOUBLE_EQ(full.curriculum_level(), 1.0);
  EXPECT_DOUBLE_EQ(curriculum.curriculum_level(), 0.25);
  InitialConditions a;
  InitialConditions b;
  for (const double level : {0.0, 0.25, 0.6, 1.0}) {
    curriculum.set_curriculum_level(level);
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      full.draw(seed, a);
      curriculum.draw(seed, b);
      EXPECT_EQ(a.target.position, b.target.position);
      const double angle = a.target.orientation.angularDistance(plain.target_orientation);
      const double staged_angle = b.target.orientation.angularDistance(plain.target_orientation);
      EXPECT_NEAR(staged_angle, level * angle, 1e-9) << "level " << level << ", seed " << seed;
      if (level == 1.0) {
        EXPECT_EQ(a.target.orientation.coeffs(), b.target.orientation.coeffs());
      }
    }
  }
  EXPECT_THROW(curriculum.set_curriculum_level(1.5), std::invalid_argument);
  EXPECT_THROW(curriculum.set_curriculum_level(std::nan("")), std::invalid_argument);
}

TEST(TrainingCurriculum, EvaluationScenarioTurnsItOffAndBadValuesAreErrors) {
  ScenarioConfig s = load_scenario("random-target-orientation");
  EXPECT_FALSE(s.training_curriculum.enabled());
  apply_scenario_overrides(
      s, "training_curriculum: {orientation_from: 0, step: 0.2, gate: 0.4, window: 30}", "t");
  EXPECT_TRUE(s.training_curriculum.enabled());
  EXPECT_DOUBLE_EQ(s.training_curriculum.step, 0.2);
  EXPECT_DOUBLE_EQ(s.training_curriculum.gate, 0.4);
  EXPECT_EQ(s.training_curriculum.window, 30);
  const ScenarioConfig e = evaluation_scenario(s);
  EXPECT_FALSE(e.training_curriculum.enabled());
  EXPECT_DOUBLE_EQ(ScenarioSampler(e, scenario_model(e)).curriculum_level(), 1.0);
  const auto message_of = [&](const std::string& yaml) {
    try {
      ScenarioConfig c = load_scenario("random-target-orientation");
      apply_scenario_overrides(c, yaml, "t");
      return std::string("no error");
    } catch (const std::exception& ex) {
      return std::string(ex.what());
    }
  };
  EXPECT_NE(message_of("training_curriculum: {orientation_from: -0.1}").find("orientation_from"),
            std::string::npos);
  EXPECT_NE(message_of("training_curriculum: {step: 0}").find("step"), std::string::npos);
  EXPECT_NE(message_of("training_curriculum: {gate: 2}").find("gate"), std::string::npos);
  EXPECT_NE(message_of("training_curriculum: {window: 0}").find("window"), std::string::npos);
  EXPECT_NE(message_of("training_curriculum: {level: 0}").find("level"), std::string::npos);
}

std::string run_and_capture(const std::string& command) {
  std::string out;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0) out.append(buf.data(), n);
  return out;
}

TEST(ScenarioSampler, SameEpisodeInTwoProcesses) {
  const std::string cmd = std::string(FREEFLOAT_BINARY) +
                          " env-episode --scenario random-all --seed 12345 --steps 30 "
                          "--set noise.kind=gaussian 2>&1";
  const std::string first = run_and_capture(cmd);
  const std::string second = run_and_capture(cmd);
  ASSERT_NE(first.find("\"redraws\""), std::string::npos) << first;
  EXPECT_EQ(std::count(first.begin(), first.end(), '\n'), 31) << first;
  EXPECT_EQ(first, second);
  const std::string other = run_and_capture(std::string(FREEFLOAT_BINARY) +
                                            " env-episode --scenario random-all --seed 12346 "
                                            "--steps 30 --set noise.kind=gaussian 2>&1");
  EXPECT_NE(first, other);
}

}  // namespace
}  // namespace freefloat::envs
