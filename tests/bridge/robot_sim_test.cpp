// The simulated controller: status stream, limit requests, servo following,
// and each alarm raised for a client that provokes it (and only then).
#include "bridge_test_util.hpp"
#include "freefloat/bridge/kinematics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;
using testing::kDeg;

// Starts a session and returns the first status.
StatusPacket begin(RawClient& c) {
  c.start();
  const auto s = c.status();
  if (!s) throw std::runtime_error("no status after start");
  return *s;
}

// Answers one status per entry of `path`; returns the status after the last command.
std::optional<StatusPacket> drive(RawClient& c, StatusPacket s,
                                  const std::vector<JointVector>& path, bool last_data = false) {
  for (std::size_t k = 0; k < path.size(); ++k) {
    c.command(s, path[k], last_data && k + 1 == path.size());
    const auto next = c.status();
    if (!next) return std::nullopt;
    s = *next;
  }
  return s;
}

std::string only_alarm(const RobotSim& sim) {
  EXPECT_TRUE(eventually([&] { return !sim.alarms().empty(); }));
  const auto a = sim.alarms();
  if (a.empty()) return "none";
  EXPECT_EQ(a.size(), 1U) << a.back().code;
  return a.front().code + " " + a.front().message;
}

TEST(RobotSim, SendsAStatusEveryCycleWithConsecutiveSequences) {
  RobotSim sim(sim_options());
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  EXPECT_TRUE(s.has(kStatusReady | kStatusSysReady));
  EXPECT_NEAR(joints_of(s)[3], 0.3, 1e-6);
  // The Cartesian fields: the flange by forward kinematics, mm and W, P, R degrees.
  const Kinematics kin(m20id25());
  const Eigen::Isometry3d T = kin.forward(joints_of(s));
  EXPECT_NEAR(s.cartesian[0], T.translation().x() * 1000, 0.05);
  EXPECT_NEAR(s.cartesian[2], T.translation().z() * 1000, 0.05);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(s.cartesian[5] * kDeg, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(s.cartesian[4] * kDeg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(s.cartesian[3] * kDeg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_LT((R - T.rotation()).norm(), 1e-5);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20; ++i) {
    const auto n = c.status();
    ASSERT_TRUE(n);
    EXPECT_EQ(n->sequence, s.sequence + 1);
    s = *n;
  }
  const double per_cycle =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 20;
  EXPECT_GT(per_cycle, 0.004);  // paced, not a burst (8 ms nominal; loose for a loaded VM)
  c.stop();
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_TRUE(sim.alarms().empty());
}

TEST(RobotSim, AnswersLimitRequestsWithTheModelsLimits) {
  RobotSimOptions o = sim_options();
  RobotSim sim(o);
  RawClient c(sim.url());
  c.send(encode(LimitRequest{1, 6, LimitKind::kVelocity}));
  auto p = c.receive();
  ASSERT_TRUE(p && std::holds_alternative<LimitReply>(*p));
  EXPECT_NEAR(std::get<LimitReply>(*p).value, 720.0, 1e-3);
  c.send(encode(LimitRequest{1, 2, LimitKind::kJerk}));
  p = c.receive();
  ASSERT_TRUE(p && std::holds_alternative<LimitReply>(*p));
  EXPECT_EQ(std::get<LimitReply>(*p).axis, 2U);
  EXPECT_NEAR(std::get<LimitReply>(*p).value, o.model.limits.max_jerk[1] / kDeg, 1e-2);
}

TEST(RobotSim, FollowsASmoothMoveWithoutAlarmAndEndsOnLastData) {
  RobotSimOptions o = sim_options();
  o.servo_tau_s = 0.01;
  RobotSim sim(o);
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  const JointVector q0 = joints_of(s);
  JointVector goal = q0;
  goal[0] += 2.0 * kDeg;
  goal[2] -= 1.0 * kDeg;
  std::vector<JointVector> path;
  const int n = 150;  // 1.2 s minimum-jerk move: well inside every limit
  for (int k = 1; k <= n; ++k) {
    const double u = double(k) / n;
    path.push_back(q0 + (goal - q0) * (u * u * u * (10 - 15 * u + 6 * u * u)));
  }
  const auto end = drive(c, s, path, true);
  ASSERT_TRUE(end);
  EXPECT_FALSE(end->has(kStatusReady));  // the stream ended with last_data
  EXPECT_TRUE(sim.alarms().empty()) << sim.alarms().front().message;
  EXPECT_EQ(sim.state(), SimState::kFinished);
  EXPECT_EQ(sim.commands_accepted(), std::uint64_t(n));
  c.stop();
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_EQ(sim.sessions_completed(), 1U);
  EXPECT_TRUE(eventually([&] { return (sim.actual() - goal).norm() < 1e-4; }));
}

TEST(RobotSim, Motn720OnAJumpFromTheActualPosition) {
  RobotSim sim(sim_options());
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  JointVector q = joints_of(s);
  q[1] += 5.0 * kDeg;  // 5 deg in one 8 ms cycle
  c.command(s, q);
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-720 J2 jumps"));
  EXPECT_EQ(sim.state(), SimState::kAlarm);
  // Any alarm ends streaming: the ready bits drop and commands are not taken.
  // A status or two sent before the alarm may still be queued in the socket
  // on a loaded host, so look at the next few; once dropped, they stay down.
  bool dropped = false;
  for (int i = 0; i < 5; ++i) {
    const auto after = c.status();
    ASSERT_TRUE(after);
    const bool ready = (after->status & (kStatusReady | kStatusSysReady)) != 0;
    if (dropped) {
      EXPECT_FALSE(ready) << "ready again in status " << i;
    }
    dropped = dropped || !ready;
  }
  EXPECT_TRUE(dropped);
  EXPECT_EQ(sim.commands_accepted(), 0U);
}

TEST(RobotSim, Motn721OnVelocity) {
  RobotSimOptions o = sim_options();
  o.model.limits.max_acceleration.setConstant(1e9);
  o.model.limits.max_jerk.setConstant(1e12);
  RobotSim sim(o);
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  JointVector q = joints_of(s);
  q[0] += 1.2 * o.model.limits.max_velocity[0] * 0.008;  // 1.2 x vmax, below the jump threshold
  c.command(s, q);
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-721 J1 velocity"));
}

TEST(RobotSim, Motn721OnAcceleration) {
  RobotSimOptions o = sim_options();
  o.model.limits.max_jerk.setConstant(1e12);
  RobotSim sim(o);
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  JointVector q = joints_of(s);
  q[4] += 0.5 * o.model.limits.max_velocity[4] * 0.008;  // half speed from rest in one cycle
  c.command(s, q);
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-721 J5 acceleration"));
}

TEST(RobotSim, Motn722OnJerk) {
  RobotSim sim(sim_options());
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  JointVector q = joints_of(s);
  // a = 100 deg/s^2 (< 420) reached in one cycle: jerk 12 500 deg/s^3 (> 4 200).
  q[0] += 100.0 * 0.008 * 0.008 * kDeg;
  c.command(s, q);
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-722 J1 jerk"));
}

TEST(RobotSim, Motn603WhenTheStreamStopsWhileTheControllerWaits) {
  RobotSimOptions o = sim_options();
  o.missed_cycles = 3;
  RobotSim sim(o);
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  const JointVector hold = joints_of(s);
  const auto last = drive(c, s, std::vector<JointVector>(10, hold));
  ASSERT_TRUE(last);
  // Stop answering: after more than missed_cycles statuses the controller alarms.
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-603"));
  // Waiting after start without any command is not an alarm.
  RobotSim quiet(sim_options());
  RawClient c2(quiet.url());
  begin(c2);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(quiet.alarms().empty());
}

TEST(RobotSim, Motn625OnMalformedAndMisOrderedPackets) {
  {  // malformed: 10 bytes from the streaming client
    RobotSim sim(sim_options());
    RawClient c(sim.url());
    begin(c);
    const std::array<std::uint8_t, 10> junk{0, 0, 0, 1, 0, 0, 0, 1, 0, 0};
    c.send(junk);
    EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-625 malformed packet"));
  }
  {  // ahead of the status
    RobotSim sim(sim_options());
    RawClient c(sim.url());
    StatusPacket s = begin(c);
    c.command(s, joints_of(s), false, 5);
    EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-625 command sequence"));
    EXPECT_THAT(sim.alarms().front().message, HasSubstr("ahead"));
  }
  {  // a status answered twice
    RobotSim sim(sim_options());
    RawClient c(sim.url());
    StatusPacket s = begin(c);
    c.command(s, joints_of(s));
    c.command(s, joints_of(s));
    EXPECT_THAT(only_alarm(sim), HasSubstr("out of order"));
  }
  {  // wrong version inside the session
    RobotSim sim(sim_options());
    RawClient c(sim.url());
    StatusPacket s = begin(c);
    CommandPacket cmd;
    cmd.version = 2;
    cmd.sequence = s.sequence;
    const WireJoints w = to_wire(joints_of(s));
    std::copy(w.begin(), w.end(), cmd.target.begin());
    c.send(encode(cmd));
    EXPECT_THAT(only_alarm(sim), HasSubstr("version 2"));
  }
}

TEST(RobotSim, Motn017OutsideTheJointLimits) {
  RobotSimOptions o = sim_options();
  o.initial[0] = o.model.limits.upper[0] - 1e-6;
  o.model.limits.max_jerk.setConstant(1e12);
  o.model.limits.max_acceleration.setConstant(1e9);
  RobotSim sim(o);
  RawClient c(sim.url());
  StatusPacket s = begin(c);
  JointVector q = joints_of(s);
  q[0] = o.model.limits.upper[0] + 0.01 * kDeg;
  c.command(s, q);
  EXPECT_THAT(only_alarm(sim), HasSubstr("MOTN-017 J1"));
}

TEST(RobotSim, IgnoresOtherClientsAndRefusesAnotherVersion) {
  RobotSimOptions o = sim_options();
  o.version = 2;
  RobotSim sim(o);
  RawClient wrong(sim.url(), 1);
  wrong.start();
  EXPECT_FALSE(wrong.status(std::chrono::milliseconds(100)));
  EXPECT_EQ(sim.state(), SimState::kIdle);
  RawClient c(sim.url(), 2);
  StatusPacket s = begin(c);
  EXPECT_EQ(s.version, 2U);
  RawClient intruder(sim.url(), 2);
  intruder.command(s, joints_of(s) * 2.0);  // not the session's client: ignored
  intruder.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_TRUE(sim.alarms().empty());
  EXPECT_NE(sim.state(), SimState::kIdle);
}

TEST(RobotSim, SilentControllerSendsNothing) {
  RobotSim sim(sim_options());
  RawClient c(sim.url());
  begin(c);
  sim.set_silent(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  while (c.status(std::chrono::milliseconds(1))) {
  }
  EXPECT_FALSE(c.status(std::chrono::milliseconds(100)));
  sim.set_silent(false);
  EXPECT_TRUE(c.status(std::chrono::milliseconds(200)));
}

TEST(RobotSim, RejectsBadOptions) {
  RobotSimOptions o = sim_options();
  o.cycle_s = 0.005;
  EXPECT_THROW(RobotSim{o}, std::invalid_argument);
  o = sim_options();
  o.version = 4;
  EXPECT_THROW(RobotSim{o}, std::invalid_argument);
  o = sim_options();
  o.initial[1] = 3.0;  // 172 deg, J2's limit is 160
  EXPECT_THROW(RobotSim{o}, std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::bridge
