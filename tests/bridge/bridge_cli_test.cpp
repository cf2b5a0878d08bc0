// `freefloat bridge` and `freefloat robot-sim` as a user runs them, end to
// end on loopback: the §7.6 mission (target pose (1.0950, 0.1510, 0.6384,
// 0, 0, 0)) planned with a policy snapshot and streamed to two simulated
// controllers; the logged joint streams must reproduce the simulated EE and
// target paths mapped through kinematic equivalence, and no alarm may fire.
#include "bridge_e2e_util.hpp"

#include "../support/child_process.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;

const std::string kTargetPose = "1.0950,0.1510,0.6384,0,0,0";

TEST(BridgeCli, DryRunWritesTheJointStreamsWithoutSending) {
  const TempDir dir("bridge-dry");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const CommandResult r =
      run_freefloat("bridge --policy " + policy + " --target-pose " + kTargetPose +
                    " --dry-run --max-steps 40 --testbed " + testbed_path() + " --out " + dir.path);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("dry run complete"));
  for (const char* f :
       {"robot_a_joints.csv", "robot_b_joints.csv", "simulation.csv", "mission.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir.path + "/" + f)) << f;
  }
  const auto rows = read_csv(dir.path + "/robot_a_joints.csv");
  ASSERT_GT(rows.size(), 40U * 3);  // 25 ms steps in 8 ms cycles, plus the approach
  EXPECT_EQ(rows[0][0], "sample");
  EXPECT_EQ(rows[0][2], "j1_deg");
  EXPECT_FALSE(std::filesystem::exists(dir.path + "/robot_a_packets.csv"));  // nothing sent
}

TEST(BridgeCli, ClearErrorsForBadInput) {
  const TempDir dir("bridge-bad");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  CommandResult r =
      run_freefloat("bridge --policy " + policy +
                    " --target-pose 1.0,0.2,zz,0,0,0 --dry-run --testbed " + testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("freefloat: error:"));
  EXPECT_THAT(r.output, HasSubstr("1.0,0.2,zz,0,0,0"));

  r = run_freefloat("bridge --policy " + policy + " --target-pose " + kTargetPose + " --testbed " +
                    testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--robot-a udp://HOST:PORT --robot-b udp://HOST:PORT"));

  r = run_freefloat("bridge --policy " + policy + " --target-pose " + kTargetPose +
                    " --robot-a udp://127.0.0.1:0 --robot-b udp://127.0.0.1:5 --testbed " +
                    testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("outside 1..65535"));

  // A target robot B cannot reach: IK fails and nothing is streamed.
  r = run_freefloat("bridge --policy " + policy +
                    " --target-pose 9.0,0.0,0.6,0,0,0 --dry-run --max-steps 10 --testbed " +
                    testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("mission stopped at plan"));
  EXPECT_THAT(r.output, HasSubstr("robot B"));

  // Nobody listening: the probe times out with the robot's name.
  UdpSocket silent("127.0.0.1", 0);
  const std::string url = "udp://127.0.0.1:" + std::to_string(silent.local_port());
  r = run_freefloat("bridge --policy " + policy + " --target-pose " + kTargetPose + " --robot-a " +
                    url + " --robot-b " + url + " --testbed " + testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("mission stopped at probe: robot A"));
}

TEST(BridgeCli, RobotSimCommandListensAndReports) {
  const CommandResult r =
      run_freefloat("robot-sim --port 0 --cycle-ms 4 --version 2 --seconds 0.2 --model " +
                    source_path("configs/testbed/m20id25.yaml"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("robot-sim: listening on udp://127.0.0.1:"));
  EXPECT_THAT(r.output, HasSubstr("cycle 4 ms, protocol version 2"));
  EXPECT_THAT(r.output, HasSubstr("0 alarm(s)"));
  const CommandResult bad = run_freefloat("robot-sim --port 0 --cycle-ms 5");
  EXPECT_NE(bad.status, 0);
}

TEST(BridgeCli, ServeShutsDownCleanlyOnSigterm) {
  const TempDir dir("bridge-serve");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const std::string log = dir.path + "/serve.log";
  const std::string tb = testbed_path();
  testing_support::ChildProcess serve({"bridge", "serve", "--policy", policy, "--listen",
                                       "tcp://127.0.0.1:*", "--dry-run", "--testbed", tb},
                                      log, testing_support::ChildProcess::Log::kTruncate);
  const auto log_text = [&] { return serve.log(); };
  EXPECT_TRUE(
      eventually([&] { return log_text().find("listening on tcp://") != std::string::npos; },
                 std::chrono::milliseconds(10000)))
      << log_text();
  serve.kill(SIGTERM);
  const int status = serve.wait(std::chrono::milliseconds(5000));
  ASSERT_NE(status, -1) << "still running 5 s after SIGTERM:\n" << log_text();
  EXPECT_EQ(status, 0) << log_text();
  EXPECT_THAT(log_text(), HasSubstr("bridge serve: stopped (state idle)"));
  EXPECT_THAT(log_text(), HasSubstr("dry run: nothing is sent to robots"));
}

TEST(BridgeCli, ServeCurveFlagsComeInPairs) {
  const TempDir dir("bridge-serve-curve");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const std::string keys = dir.path + "/keys";
  CommandResult r = run_freefloat("keygen --out " + keys + " --name bridge");
  if (r.status != 0) GTEST_SKIP() << "keygen unavailable: " << r.output;
  const std::string common = "bridge serve --policy " + policy +
                             " --listen tcp://127.0.0.1:* --dry-run --testbed " + testbed_path();
  r = run_freefloat(common + " --curve-server-key " + keys + "/bridge.secret");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("needs both --curve-server-key"));
  // A directory without *.public files admits nobody: refused, not run open.
  const std::string empty = dir.path + "/none";
  std::filesystem::create_directories(empty);
  r = run_freefloat(common + " --curve-server-key " + keys + "/bridge.secret --curve-authorized " +
                    empty);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("holds no *.public key file"));
  // An operator key without CURVE on the socket means nothing: refused.
  r = run_freefloat(common + " --operator-key " + keys + "/bridge.public");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--operator-key needs CURVE"));
}

TEST(BridgeCli, ServeLiveReadingsNeedTheWholeTarget) {
  const TempDir dir("bridge-serve-readings");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const std::string payload = dir.path + "/payload.json";
  std::ofstream(payload) << R"({"mass_kg": 3, "cog_m": [0, 0, 0.1], "bias_force_n": [0, 0, 0],
                                "bias_moment_nm": [0, 0, 0]})";
  const std::string common = "bridge serve --policy " + policy +
                             " --listen tcp://127.0.0.1:* --dry-run --testbed " + testbed_path();
  CommandResult r = run_freefloat(common + " --payload " + payload);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--payload (live F/T readings) needs the target's --mass"));
  r = run_freefloat(common + " --payload " + payload + " --mass 12 --inertia 1,2");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--inertia"));
}

// payload-id's JSON and a stream of readings in, the target's motion out.
TEST(BridgeCli, DisturbanceWritesTheTargetsMotion) {
  const TempDir dir("bridge-disturbance");
  const std::string push = dir.path + "/push.csv", payload = dir.path + "/payload.json",
                    motion = dir.path + "/motion.csv";
  {
    std::ofstream out(push);
    out << "t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n"
           "0,0,0,0,2,0,-41.18793,0,0,0\n0.5,0,0,0,2,0,-41.18793,0,0,0\n"
           "1.0,0,0,0,0,0,-41.18793,0,0,0\n";
    std::ofstream(payload) << R"({"mass_kg": 4.2, "cog_m": [0, 0, 0], "bias_force_n": [0, 0, 0],)"
                              R"( "bias_moment_nm": [0, 0, 0]})";
  }
  const std::string base = "bridge disturbance --readings " + push + " --mass 12 --inertia " +
                           "0.4,0.5,0.6 --delay 0.1 --out " + motion;
  CommandResult r = run_freefloat(base + " --payload " + payload);
  ASSERT_EQ(r.status, 0) << r.output;
  // 2 N on 12 kg for 1 s (from 0.1 s to 1.1 s): 0.1667 m/s, 0.0833 m.
  EXPECT_THAT(r.output, HasSubstr("moved 0.0833 m, speed 0.1667 m/s"));
  std::ifstream in(motion);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t_s,x_m,y_m,z_m,w_deg,p_deg,r_deg", 0), 0u) << header;
  // The mission plays that motion on robot B in place of the constant tumble.
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const std::string mission = "bridge --policy " + policy + " --target-pose " + kTargetPose +
                              " --dry-run --max-steps 40 --testbed " + testbed_path() + " --out " +
                              dir.path + " --target-motion ";
  r = run_freefloat(mission + motion);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream json(dir.path + "/mission.json");
  const std::string result((std::istreambuf_iterator<char>(json)),
                           std::istreambuf_iterator<char>());
  EXPECT_THAT(result, HasSubstr(R"("target_motion":"disturbance")"));
  EXPECT_THAT(result, HasSubstr(R"("target_motion_duration_s":1.1)"));
  r = run_freefloat(mission + push);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("unknown column 'tx_nm'"));
  r = run_freefloat(base + " --payload " + push);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("not a JSON file of `bridge payload-id --json`"));
  r = run_freefloat("bridge disturbance --readings " + push + " --payload " + payload +
                    " --mass 12 --inertia 0.4,0.5 --out " + motion);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--inertia: give Ixx,Iyy,Izz"));
}

// The sensor loop from push to robot B without hardware: a scripted push
// gives the readings robot B's sensor would give (payload weight and bias
// included); `bridge disturbance` compensates and integrates them; the
// reconstructed motion follows the scripted one within 1e-6 m / 1e-6 rad
// (the motion files' 9 digits); and a mission streams it on robot B to a
// simulated controller without an alarm.
TEST(BridgeCli, AScriptedPushRunsTheSensorLoopFromReadingsToRobotB) {
  const TempDir dir("bridge-sensor-loop");
  const std::string payload = dir.path + "/payload.json", readings = dir.path + "/push.csv",
                    truth = dir.path + "/truth.csv", motion = dir.path + "/motion.csv";
  std::ofstream(payload)
      << R"({"mass_kg": 4.2, "cog_m": [0.01, -0.02, 0.12],)"
      << R"( "bias_force_n": [0.3, -0.1, 0.2], "bias_moment_nm": [0.01, 0.02, -0.01]})";
  const std::string target = " --mass 12 --inertia 0.4,0.5,0.6 --position 1.055,0,1.055";
  CommandResult r = run_freefloat(
      "bridge simulate-readings --payload " + payload + target +
      " --push 0.5,1.5,0.03,-0.02,0.01 --push 1.0,2.0,0,0,0,0.0002,0,-0.0003 --duration 3 --out " +
      readings + " --motion-out " + truth);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("readings:  751 over 3.0000 s at 250.0000 Hz (2 pushes)"));
  r = run_freefloat("bridge disturbance --readings " + readings + " --payload " + payload + target +
                    " --out " + motion);
  ASSERT_EQ(r.status, 0) << r.output;
  const std::vector<MotionSample> want = read_motion_csv(truth), got = read_motion_csv(motion);
  ASSERT_EQ(want.size(), got.size());
  double worst_position = 0.0, worst_angle = 0.0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    worst_position = std::max(worst_position, (want[i].position - got[i].position).norm());
    worst_angle = std::max(worst_angle, want[i].orientation.angularDistance(got[i].orientation));
  }
  EXPECT_GT((want.back().position - want.front().position).norm(), 1e-3);  // it did move
  EXPECT_LT(worst_position, 1e-6);
  EXPECT_LT(worst_angle, 1e-6);
  // Refused with the reason: a push that ends before it starts.
  r = run_freefloat("bridge simulate-readings --payload " + payload + target +
                    " --push 2,1,1,0,0 --duration 3 --out " + readings);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("scripted push 0: needs 0 <= start < end"));
  r = run_freefloat("bridge simulate-readings --payload " + payload + target +
                    " --push 1,2,x --duration 3 --out " + readings);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("give START,END,FX,FY,FZ[,MX,MY,MZ]"));

  // Robot B plays the reconstructed motion; both controllers stay free of alarms.
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  E2eOptions e;
  e.policy = policy;
  e.out = dir.path;
  e.max_steps = 80;
  e.target_motion = motion;
  const E2eResult run = run_e2e(e);
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("mission complete"));
  check_e2e(run, e);
  std::ifstream json(dir.path + "/mission.json");
  const std::string result((std::istreambuf_iterator<char>(json)),
                           std::istreambuf_iterator<char>());
  EXPECT_THAT(result, HasSubstr(R"("target_motion":"disturbance")"));
}

// The simulated sensor sends its readings as the UDP stream `bridge serve
// --readings-udp` takes: one datagram per reading, the file's row format.
TEST(BridgeCli, SimulatedReadingsAreSentAsAUdpStream) {
  const TempDir dir("bridge-readings-udp");
  const std::string payload = dir.path + "/payload.json", readings = dir.path + "/push.csv";
  std::ofstream(payload) << R"({"mass_kg": 4.2, "cog_m": [0.01, -0.02, 0.12],)"
                         << R"( "bias_force_n": [0.3, -0.1, 0.2], "bias_moment_nm": [0, 0, 0]})";
  UdpSocket listener("127.0.0.1", 0);
  const std::string target = " --mass 12 --inertia 0.4,0.5,0.6 --position 1.055,0,1.055";
  CommandResult r =
      run_freefloat("bridge simulate-readings --payload " + payload + target +
                    " --push 0.1,0.2,0,1,0 --duration 0.2 --out " + readings +
                    " --send-to udp://127.0.0.1:" + std::to_string(listener.local_port()));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("sent:      51 of 51 readings"));
  std::string received;
  std::array<std::uint8_t, 2048> buf{};
  int datagrams = 0;
  while (const auto n = listener.receive(buf, std::chrono::milliseconds(200))) {
    ++datagrams;
    received.append(reinterpret_cast<const char*>(buf.data()), *n);
  }
  EXPECT_EQ(datagrams, 51);
  // The datagrams, in order, are the file's rows.
  std::ifstream file(readings);
  const std::string rows((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_EQ("t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n" + received, rows);
  r = run_freefloat("bridge simulate-readings --payload " + payload + target +
                    " --push 0.1,0.2,0,1,0 --duration 0.2");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("give --out READINGS.csv, --send-to udp://HOST:PORT, or both"));
  // A serve that would take a stream it cannot use is refused with the reason.
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  r = run_freefloat("bridge serve --policy " + policy + " --dry-run --testbed " + testbed_path() +
                    " --listen tcp://127.0.0.1:* --readings-udp udp://127.0.0.1:0");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("--readings-udp needs the payload"));
  r = run_freefloat("bridge serve --policy " + policy + " --dry-run --testbed " + testbed_path() +
                    " --listen tcp://127.0.0.1:* --payload " + payload + target +
                    " --readings-udp udp://0.0.0.0:0");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("the readings stream has no CURVE"));
}

// Remote access without CURVE keys is refused unless asked for by name.
TEST(BridgeCli, ServeAllowRemoteWithoutCurveNeedsInsecure) {
  const TempDir dir("bridge-serve-insecure");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  const CommandResult r = run_freefloat(
      "bridge serve --policy " + policy +
      " --listen tcp://0.0.0.0:* --allow-remote --dry-run --testbed " + testbed_path());
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("bridge serve: --allow-remote without CURVE"));
  EXPECT_THAT(r.output, HasSubstr("--insecure"));
}

// The end-to-end check with an untrained (but gentle) snapshot:
// the plumbing, the no-alarm guarantee and the path reproduction. The slow
// test (bridge_e2e_slowtest.cpp) repeats it with a briefly trained policy.
TEST(BridgeCli, MissionOnTwoRobotSimsReproducesTheSimulatedPaths) {
  const TempDir dir("bridge-e2e");
  const std::string policy = write_test_policy(dir.path + "/policy.pb");
  E2eOptions e;
  e.policy = policy;
  e.out = dir.path;
  e.max_steps = 80;
  const E2eResult r = run_e2e(e);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("mission complete"));
  check_e2e(r, e);
}

}  // namespace
}  // namespace freefloat::bridge
