// End-to-end helpers for the bridge tests: temporary directories, test
// policies, running the freefloat binary, and the path-reproduction check
// (FK of the logged joint commands vs the simulated EE / target path mapped
// through kinematic equivalence).
#pragma once

#include "bridge_test_util.hpp"
#include "freefloat/bridge/equivalence.hpp"
#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/mission.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::bridge::testing {

struct TempDir {
  std::string path;
  explicit TempDir(const std::string& name) {
    path = (std::filesystem::temp_directory_path() /
            (name + "-" + std::to_string(::getpid()) + "-" +
             std::to_string(reinterpret_cast<std::uintptr_t>(this) & 0xFFFF)))
               .string();
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

inline std::string testbed_path() { return source_path("configs/testbed/testbed.yaml"); }

// An untrained snapshot for the `reach` scenario: a joint-space PD law
// written into the snapshot's MLP (the stand-in part A's mission tests use:
// ReLU pairs carry +-u, the tanh output saturates like a trained actor),
// action_i = tanh(kp_i (goal_i - q_i) - kd_i dq_i), q at observation 0..5,
// dq at 6..11. `gain` scales kp and kd (1: part A's gains), `goal` in rad.
inline std::string write_test_policy(const std::string& path, float gain = 1.0F,
                                     std::uint64_t seed = 1) {
  const envs::Env env(envs::load_scenario("reach"));
  policy::RandomPolicyOptions o;
  o.observation_size = env.observation_size();
  o.action_size = env.action_size();
  o.hidden = {12};
  o.seed = seed;
  o.normalizer = false;
  policy::PolicySnapshot s = policy::make_random_snapshot(o);
  const float kp[6] = {1.0F, 1.0F, 1.0F, 0.05F, 0.5F, 0.02F};
  const float kd[6] = {2.0F, 2.0F, 2.0F, 0.1F, 1.0F, 0.05F};
  const float goal[6] = {0.14F, 0.5F, 1.0F, 0.0F, 0.9F, 0.0F};
  auto& l1 = s.network.layers[0];
  auto& l2 = s.network.layers[1];
  l1.weight.setZero();
  l1.bias.setZero();
  l2.weight.setZero();
  l2.bias.setZero();
  for (int i = 0; i < 6; ++i) {
    for (int k = 0; k < 2; ++k) {
      const float sign = k == 0 ? 1.0F : -1.0F;
      l1.weight(i + 6 * k, i) = -gain * kp[i] * sign;
      l1.weight(i + 6 * k, 6 + i) = -gain * kd[i] * sign;
      l1.bias(i + 6 * k) = gain * kp[i] * goal[i] * sign;
      l2.weight(i, i + 6 * k) = sign;
    }
  }
  s.torque_limits.resize(6);
  s.torque_limits << 6, 6, 6, 3, 3, 3;
  s.metadata.scenario_name = "reach";
  policy::save_snapshot(s, path);
  return path;
}

struct CommandResult {
  int status = -1;
  std::string output;  // stdout and stderr
};

inline CommandResult run_freefloat(const std::string& args) {
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " " + args + " 2>&1";
  CommandResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) r.output += buf.data();
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string c;
    while (std::getline(s, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

// The joint commands of a packet log (robot_?_packets.csv), our convention.
inline std::vector<JointVector> logged_commands(const std::string& path) {
  std::vector<JointVector> q;
  for (const auto& row : read_csv(path)) {
    if (row.size() < 20 || row[3] != "command") continue;
    WireJoints w{};
    for (std::size_t j = 0; j < 9; ++j) w[j] = std::stof(row[11 + j]);
    q.push_back(from_wire(w));
  }
  return q;
}

struct E2eOptions {
  std::string policy;
  std::string out;
  int max_steps = 80;
  int mode = 1;
  int cycle_ms = 8;
  std::string scenario = "reach";
  std::string target_pose = "1.0950,0.1510,0.6384,0,0,0";
  // The client's watchdog: generous, as the simulated controllers share the
  // loaded test VM with everything else (a 100 ms default tripped once when
  // the fast set ran beside the slow e2e; the testbed PC keeps 100).
  int watchdog_ms = 300;
  // Path reproduction tolerances (see check_e2e).
  double position_tolerance_m = 1e-3;
  double orientation_tolerance_rad = 0.01;
  std::string target_motion;  // MOTION.csv for robot B (--target-motion); "": the constant tumble
};

struct E2eResult {
  int status = -1;
  std::string output;
  std::vector<SimAlarm> alarms_a, alarms_b;
  std::uint64_t sessions_a = 0, sessions_b = 0;
};

// Two simulated controllers (robots A and B, a few degrees off the testbed's
// home so the approach is exercised) and `freefloat bridge` against them.
inline E2eResult run_e2e(const E2eOptions& e) {
  const TestbedConfig tb = load_testbed_config(testbed_path());
  RobotSimOptions oa = sim_options(), ob = sim_options();
  oa.cycle_s = ob.cycle_s = e.cycle_ms / 1000.0;
  // MOTN-603 after 600 ms without a command, not 200: here the controllers
  // are threads of the test process and the bridge another process, on a
  // 2-core VM that CI loads with other slow tests, so a starved scheduler,
  // not the bridge, is what a tight window measures (once, one slow e2e
  // run under load 6-8 lost robot A mid-stream; the same stream passed twice
  // against robot-sim processes). What this test checks is the path and the
  // limit alarms; MOTN-603 itself has its own test (robot_sim_test.cpp).
  oa.missed_cycles = ob.missed_cycles = 75;
  oa.servo_tau_s = ob.servo_tau_s = 0.01;
  oa.initial = tb.home_A;
  oa.initial[0] += 3.0 * std::numbers::pi / 180.0;
  ob.initial = tb.home_B;
  ob.initial[4] -= 2.0 * std::numbers::pi / 180.0;
  RobotSim a(oa), b(ob);
  E2eResult r;
  const CommandResult c = run_freefloat(
      "bridge --policy " + e.policy + " --target-pose " + e.target_pose + " --robot-a " + a.url() +
      " --robot-b " + b.url() + " --mode " + std::to_string(e.mode) + " --cycle-ms " +
      std::to_string(e.cycle_ms) + " --scenario " + e.scenario + " --max-steps " +
      std::to_string(e.max_steps) + " --watchdog-ms " + std::to_string(e.watchdog_ms) +
      " --testbed " + testbed_path() + " --out " + e.out +
      (e.target_motion.empty() ? std::string() : " --target-motion " + e.target_motion));
  r.status = c.status;
  r.output = c.output;
  eventually([&] { return a.state() == SimState::kIdle && b.state() == SimState::kIdle; });
  r.alarms_a = a.alarms();
  r.alarms_b = b.alarms();
  r.sessions_a = a.sessions_completed();
  r.sessions_b = b.sessions_completed();
  return r;
}

inline double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Every simulated step's flange pose lies on the commanded path: within
// position_tolerance_m of the polyline through FK(command_i) (8 ms chords of
// a smooth path: the chord error is far below it; float32 wire rounding is
// ~1e-6 m) and within orientation_tolerance_rad of the orientation
// interpolated (slerp) at the nearest point of that polyline, so that a fast
// turning wrist is measured against the commanded motion and not against a
// command up to half a cycle away; visited in order, and the stream ends at rest.
inline void check_path(const std::vector<Eigen::Isometry3d>& want,
                       const std::vector<JointVector>& commands, const Kinematics& kin,
                       const E2eOptions& e, const std::string& robot) {
  ASSERT_GT(commands.size(), want.size()) << robot;
  std::vector<Eigen::Isometry3d> fk;
  fk.reserve(commands.size());
  for (const auto& q : commands) fk.push_back(kin.forward(q));
  std::size_t previous = 0;
  double worst_p = 0, worst_r = 0;
  for (std::size_t k = 0; k < want.size(); ++k) {
    double best_p = std::numeric_limits<double>::infinity();
    double best_r = std::numeric_limits<double>::infinity();
    std::size_t at = previous;
    for (std::size_t i = previous; i + 1 < fk.size(); ++i) {
      const double d = point_segment_distance(want[k].translation(), fk[i].translation(),
                                              fk[i + 1].translation());
      if (d < best_p - 1e-12) {
        best_p = d;
        at = i;
      }
    }
    // Where on segment `at` the point lies (0 when the flange stands still
    // and only turns: then every sub-cycle orientation on the segment counts).
    const Eigen::Vector3d ab = fk[at + 1].translation() - fk[at].translation();
    const Eigen::Quaterniond qa(fk[at].linear()), qb(fk[at + 1].linear());
    const auto slerp_error = [&](double t) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = qa.slerp(t, qb).toRotationMatrix();
      return orientation_error(want[k], T);
    };
    if (ab.squaredNorm() > 1e-12) {
      const double t = std::clamp(
          (want[k].translation() - fk[at].translation()).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      best_r = slerp_error(t);
    }
    for (int s = 0; s <= 16; ++s) best_r = std::min(best_r, slerp_error(s / 16.0));
    worst_p = std::max(worst_p, best_p);
    worst_r = std::max(worst_r, best_r);
    EXPECT_LE(best_p, e.position_tolerance_m) << robot << " step " << k;
    EXPECT_LE(best_r, e.orientation_tolerance_rad) << robot << " step " << k;
    previous = at;  // in order: a later step is never matched before an earlier one
  }
  // The stream ends at rest (the plan decelerates past the last step).
  const std::size_t n = commands.size();
  EXPECT_LT((commands[n - 1] - commands[n - 2]).cwiseAbs().maxCoeff(), 1e-5) << robot;
  std::cout << robot << ": " << want.size() << " steps, " << commands.size()
            << " commands, worst path error " << worst_p * 1000 << " mm, " << worst_r << " rad\n";
}

inline void check_e2e(const E2eResult& r, const E2eOptions& e) {
  EXPECT_TRUE(r.alarms_a.empty()) << r.alarms_a.front().code << " " << r.alarms_a.front().message;
  EXPECT_TRUE(r.alarms_b.empty()) << r.alarms_b.front().code << " " << r.alarms_b.front().message;
  EXPECT_EQ(r.sessions_a, 1U);
  EXPECT_EQ(r.sessions_b, 1U);
  // The simulated mission again, in this process, with the same options.
  const TestbedConfig tb = load_testbed_config(testbed_path());
  const Kinematics kin(load_robot_model(robot_model_path(tb)));
  const policy::PolicySnapshot snapshot = policy::load_snapshot(e.policy);
  const policy::Policy pol(snapshot);
  MissionOptions mo;
  mo.scenario = e.scenario;
  if (!e.target_motion.empty()) mo.tumble.motion = read_motion_csv(e.target_motion);
  // The observation the policy was trained on, as `freefloat bridge` does.
  mo.observation = envs::observation_options_of(snapshot.metadata.observation_names);
  mo.max_steps = e.max_steps;
  mo.mode = e.mode == 1 ? EquivalenceMode::kInertial : EquivalenceMode::kBaseRelative;
  const SimulatedMission sim = simulate_mission(pol, parse_target_pose(e.target_pose), tb, mo);
  ASSERT_EQ(sim.ee.size(), static_cast<std::size_t>(e.max_steps) + 1);
  std::vector<Eigen::Isometry3d> want_a, want_b;
  for (std::size_t k = 0; k < sim.ee.size(); ++k) {
    want_a.push_back(robot_a_flange(tb, mo.mode, sim.ee[k], sim.base[k]));
    want_b.push_back(robot_b_flange(tb, mo.mode, sim.target[k], sim.base[k]));
  }
  check_path(want_a, logged_commands(e.out + "/robot_a_packets.csv"), kin, e, "robot A");
  check_path(want_b, logged_commands(e.out + "/robot_b_packets.csv"), kin, e, "robot B");
}

}  // namespace freefloat::bridge::testing
