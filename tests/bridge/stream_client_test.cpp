// The safe client against the simulated controller (and a fake one that
// misbehaves): limits read, live start, one command per status echoing its
// sequence, the watchdog, alarms, safety refusals, abort, sequence anomalies.
#include "freefloat/bridge/stream_client.hpp"

#include "bridge_test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <thread>
#include <vector>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;
using testing::kDeg;

// Minimum-jerk move a -> b over `seconds`, sampled every `dt`, with analytic rates.
JointTrajectory min_jerk(const JointVector& a, const JointVector& b, double seconds,
                         double dt = 0.008) {
  JointTrajectory t;
  t.cycle_s = dt;
  const int n = static_cast<int>(std::ceil(seconds / dt));
  for (int k = 0; k <= n; ++k) {
    const double u = double(k) / n;
    const double s = u * u * u * (10 - 15 * u + 6 * u * u);
    const double ds = (30 * u * u - 60 * u * u * u + 30 * u * u * u * u) / (n * dt);
    const double dds = (60 * u - 180 * u * u + 120 * u * u * u) / (n * dt * n * dt);
    t.position.push_back(a + (b - a) * s);
    t.velocity.push_back((b - a) * ds);
    t.acceleration.push_back((b - a) * dds);
  }
  return t;
}

StreamClientOptions client_options(const std::string& log = "") {
  StreamClientOptions o;
  o.name = "robot A";
  o.bind_host = "127.0.0.1";
  o.log_csv = log;
  o.connect_timeout = std::chrono::milliseconds(1000);
  // Generous for a loaded 2-core VM running tests side by side.
  o.status_timeout = std::chrono::milliseconds(300);
  return o;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          (name + "-" + std::to_string(::getpid()) + ".csv"))
      .string();
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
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

TEST(StreamClient, ProbeReadsTheControllersLimitsAndTheLiveJoints) {
  RobotSimOptions so = sim_options();
  so.limit_scale = 0.8;  // the controller is stricter than the file
  RobotSim sim(so);
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options());
  const ProbeResult p = c.probe();
  EXPECT_TRUE(p.limits_from_controller);
  EXPECT_LT((p.live - so.initial).cwiseAbs().maxCoeff(), 1e-6);
  for (int i = 0; i < kRobotJoints; ++i) {
    EXPECT_NEAR(p.limits.max_velocity[i], 0.8 * so.model.limits.max_velocity[i], 1e-5);
    EXPECT_NEAR(p.limits.max_jerk[i], 0.8 * so.model.limits.max_jerk[i], 1e-3);
  }
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_TRUE(sim.alarms().empty());
}

TEST(StreamClient, StreamsEverySampleAnsweringEachStatusOnceWithoutAlarm) {
  RobotSim sim(sim_options());
  const std::string log = temp_path("stream-client-ok");
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options(log));
  const ProbeResult p = c.probe();
  JointVector goal = p.live;
  goal[0] += 10 * kDeg;
  goal[1] -= 5 * kDeg;
  goal[5] += 20 * kDeg;
  const JointTrajectory t = min_jerk(p.live, goal, 1.5);
  const StreamReport r = c.stream(t);
  ASSERT_TRUE(r.ok) << r.fault;
  EXPECT_EQ(r.samples_streamed, t.size());
  EXPECT_EQ(r.commands_sent, t.size());
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_TRUE(sim.alarms().empty()) << sim.alarms().front().message;
  EXPECT_EQ(sim.commands_accepted(), t.size());
  EXPECT_EQ(sim.sessions_completed(), 1U);
  EXPECT_LT((sim.commanded() - goal).cwiseAbs().maxCoeff(), 1e-5);

  // The log: every command echoes the status just before it, exactly once;
  // the last command has last_data = 1 and is followed by stop.
  const auto rows = read_csv(log);
  ASSERT_GT(rows.size(), 2 * t.size());
  EXPECT_EQ(rows[0][0], "time_s");
  EXPECT_EQ(rows[0].size(), 20U);
  std::string last_status_seq;
  std::size_t commands = 0;
  bool answered = true;
  bool seen_start = false;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    ASSERT_EQ(row.size(), 20U) << "row " << i;
    if (row[3] == "start") seen_start = true;
    if (!seen_start || row[3] == "limit_request" || row[3] == "limit_reply") continue;
    if (row[3] == "status" && commands < t.size()) {
      if (commands > 0) {
        EXPECT_TRUE(answered) << "status " << last_status_seq << " unanswered";
      }
      last_status_seq = row[5];
      answered = false;
    }
    if (row[3] == "command") {
      EXPECT_EQ(row[5], last_status_seq) << "row " << i;
      EXPECT_FALSE(answered) << "status " << last_status_seq << " answered twice";
      answered = true;
      ++commands;
      EXPECT_EQ(row[7], commands == t.size() ? "1" : "0");
    }
  }
  EXPECT_EQ(commands, t.size());
  EXPECT_EQ(rows.back()[3], "stop");
  // The last command's joints are the goal on the wire (degrees, J3 relative to J2).
  const WireJoints want = to_wire(goal);
  for (std::size_t i = rows.size() - 1; i > 0; --i) {
    if (rows[i][3] != "command") continue;
    for (std::size_t j = 0; j < 6; ++j) EXPECT_NEAR(std::stod(rows[i][11 + j]), want[j], 1e-4);
    break;
  }
  std::filesystem::remove(log);
}

TEST(StreamClient, NeverStartsAwayFromTheLivePosition) {
  RobotSim sim(sim_options());
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options());
  const ProbeResult p = c.probe();
  JointVector assumed = p.live;
  assumed[1] += 1 * kDeg;
  const StreamReport r = c.stream(min_jerk(assumed, assumed, 0.2));
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.fault, HasSubstr("not where the trajectory starts: J2"));
  EXPECT_EQ(r.commands_sent, 0U);
  EXPECT_EQ(sim.commands_accepted(), 0U);
  EXPECT_TRUE(sim.alarms().empty());
}

TEST(StreamClient, WatchdogStopsStreamingWhenStatusesStop) {
  RobotSim sim(sim_options());
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options());
  const ProbeResult p = c.probe();
  JointVector goal = p.live;
  goal[0] += 20 * kDeg;
  const JointTrajectory t = min_jerk(p.live, goal, 3.0);
  std::thread cut([&] {
    eventually([&] { return sim.commands_accepted() >= 50; }, std::chrono::milliseconds(5000));
    sim.set_silent(true);
  });
  const auto t0 = std::chrono::steady_clock::now();
  const StreamReport r = c.stream(t);
  cut.join();
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.fault, HasSubstr("watchdog: no status for 300 ms"));
  EXPECT_LT(r.commands_sent, t.size());
  EXPECT_GE(r.commands_sent, 50U);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
}

TEST(StreamClient, ReportsAControllerAlarmAndStops) {
  RobotSimOptions so = sim_options();
  so.limit_scale = 0.5;  // the controller is stricter than the client believes
  RobotSim sim(so);
  StreamClientOptions o = client_options();
  o.read_limits = false;
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), o);
  const ProbeResult p = c.probe();
  JointVector goal = p.live;
  // 1.2 s min-jerk over 80 deg: peak acceleration 321 deg/s^2 and jerk 2 778
  // deg/s^3, inside the file's limits less 5 % but over half of them.
  goal[0] += 80 * kDeg;
  const StreamReport r = c.stream(min_jerk(p.live, goal, 1.2));
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.fault, HasSubstr("left the ready state"));
  ASSERT_FALSE(sim.alarms().empty());
  EXPECT_THAT(sim.alarms().front().code, ::testing::StartsWith("MOTN-72"));
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));  // stop was sent
}

TEST(StreamClient, SafetyLayerRefusesAnUnsafeSampleBeforeTheWire) {
  RobotSim sim(sim_options());
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options());
  const ProbeResult p = c.probe();
  JointVector goal = p.live;
  goal[2] += 5 * kDeg;
  JointTrajectory t = min_jerk(p.live, goal, 1.0);
  t.position[60][2] += 3 * kDeg;  // a jump in the middle
  const StreamReport r = c.stream(t);
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.fault, HasSubstr("safety check refused sample 60"));
  EXPECT_EQ(r.samples_streamed, 60U);
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_TRUE(sim.alarms().empty()) << sim.alarms().front().message;  // nothing unsafe was sent
}

TEST(StreamClient, AbortSlowsToRestAlongThePathWithoutAlarm) {
  RobotSim sim(sim_options());
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), client_options());
  const ProbeResult p = c.probe();
  JointVector goal = p.live;
  goal[0] += 90 * kDeg;
  goal[3] += 60 * kDeg;
  const JointTrajectory t = min_jerk(p.live, goal, 2.0);  // peak 84 deg/s on J1
  std::thread stopper([&] {
    eventually([&] { return sim.commands_accepted() >= t.size() / 2; },
               std::chrono::milliseconds(5000));
    c.request_abort();
  });
  const StreamReport r = c.stream(t);
  stopper.join();
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.aborted);
  EXPECT_THAT(r.fault, HasSubstr("aborted on request"));
  EXPECT_LT(r.samples_streamed, t.size());
  EXPECT_GT(r.commands_sent, r.samples_streamed);  // the slow-down ramp
  EXPECT_TRUE(eventually([&] { return sim.state() == SimState::kIdle; }));
  EXPECT_TRUE(sim.alarms().empty()) << sim.alarms().front().message;
  // Stopped short of the goal, on the path (J4/J1 ratio of the straight joint path).
  const JointVector end = sim.commanded();
  EXPECT_GT((goal - end)[0], 1 * kDeg);
  EXPECT_NEAR((end - p.live)[3] / (end - p.live)[0], 60.0 / 90.0, 1e-3);
}

// A fake controller that skips a status sequence number.
TEST(StreamClient, AbortsOnASequenceAnomaly) {
  UdpSocket fake("127.0.0.1", 0);
  std::atomic<bool> got_stop{false};
  const JointVector live = sim_options().initial;
  std::thread robot([&] {
    std::array<std::uint8_t, 256> buf{};
    UdpPeer client;
    std::uint32_t seq = 100;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    bool started = false;
    while (std::chrono::steady_clock::now() < end && !got_stop) {
      UdpPeer from;
      const auto n = fake.receive(buf, std::chrono::milliseconds(8), &from);
      if (n) {
        const ClientPacket p = decode_client_packet({buf.data(), *n});
        if (const auto* r = std::get_if<LimitRequest>(&p)) {
          fake.send_to(from, encode(LimitReply{1, r->axis, r->kind, 1000.0F}));
        } else if (std::holds_alternative<StartPacket>(p)) {
          client = from;
          started = true;
        } else if (std::holds_alternative<StopPacket>(p)) {
          if (seq > 103) got_stop = true;
          started = false;
        }
      }
      if (started) {
        StatusPacket s;
        s.sequence = ++seq == 104 ? ++seq : seq;  // 101, 102, 103, 105: 104 skipped
        s.status = kStatusReady | kStatusSysReady;
        const WireJoints w = to_wire(live);
        std::copy(w.begin(), w.end(), s.joint.begin());
        fake.send_to(client, encode(s));
      }
    }
  });
  StreamClient c(resolve_udp_peer("udp://127.0.0.1:" + std::to_string(fake.local_port())),
                 m20id25(), client_options());
  const ProbeResult p = c.probe();
  const StreamReport r = c.stream(min_jerk(p.live, p.live, 1.0));
  robot.join();
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.fault, HasSubstr("sequence anomaly: status 105 after 103"));
  EXPECT_TRUE(got_stop.load());
}

// The limit reply's layout is assumed (stream_motion.hpp kLimitReplySize): a
// controller answering with another size is refused with a clear error at
// the probe, before any start.
TEST(StreamClient, RefusesALimitReplyOfAnotherSize) {
  for (const std::size_t size : {std::size_t{16}, std::size_t{24}}) {
    UdpSocket fake("127.0.0.1", 0);
    std::atomic<bool> stop{false}, got_start{false};
    std::thread robot([&] {
      std::array<std::uint8_t, 256> buf{};
      while (!stop) {
        UdpPeer from;
        const auto n = fake.receive(buf, std::chrono::milliseconds(5), &from);
        if (!n) continue;
        const ClientPacket p = decode_client_packet({buf.data(), *n});
        if (const auto* r = std::get_if<LimitRequest>(&p)) {
          // The request echoed (16 B), or a reply with a 4-byte tail (24 B).
          const auto reply = encode(LimitReply{1, r->axis, r->kind, 1000.0F});
          std::vector<std::uint8_t> out(size, 0);
          std::copy_n(reply.begin(), std::min(size, reply.size()), out.begin());
          fake.send_to(from, out);
        } else if (std::holds_alternative<StartPacket>(p)) {
          got_start = true;
        }
      }
    });
    StreamClient c(resolve_udp_peer("udp://127.0.0.1:" + std::to_string(fake.local_port())),
                   m20id25(), client_options());
    try {
      (void)c.probe();
      ADD_FAILURE() << "a " << size << "-byte limit reply was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_THAT(e.what(), HasSubstr("invalid answer to a limit request"));
      EXPECT_THAT(e.what(),
                  HasSubstr("limit reply packet: " + std::to_string(size) + " bytes, expected 20"));
      EXPECT_THAT(e.what(), HasSubstr("this layout is assumed"));
    }
    stop = true;
    robot.join();
    EXPECT_FALSE(got_start.load()) << "the client started streaming after a bad limit reply";
  }
}

TEST(StreamClient, ClearErrorsForAWrongVersionOrAMissingRobot) {
  RobotSimOptions so = sim_options();
  so.version = 3;
  RobotSim sim(so);
  StreamClientOptions o = client_options();
  o.connect_timeout = std::chrono::milliseconds(200);
  StreamClient c(resolve_udp_peer(sim.url()), m20id25(), o);
  try {
    c.probe();
    ADD_FAILURE() << "probe succeeded against a version-3 controller with version 1";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no status within 200 ms"));
    EXPECT_THAT(e.what(), HasSubstr("protocol version 1"));
  }
  UdpSocket nobody("127.0.0.1", 0);  // bound, never answers
  StreamClient c2(resolve_udp_peer("udp://127.0.0.1:" + std::to_string(nobody.local_port())),
                  m20id25(), o);
  EXPECT_THROW(
      {
        try {
          c2.probe();
        } catch (const std::runtime_error& e) {
          EXPECT_THAT(e.what(), HasSubstr("did not answer the limit request for J1 velocity"));
          throw;
        }
      },
      std::runtime_error);
  EXPECT_THROW(resolve_udp_peer("udp://127.0.0.1:99999"), std::invalid_argument);
  EXPECT_THROW(resolve_udp_peer("tcp://127.0.0.1:5"), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::bridge
