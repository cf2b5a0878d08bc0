// `bridge serve` as a block: the request API, the state machine, refusal
// while a mission streams, faults (unreachable robot, controller alarm)
// reported and kept until reset, abort -> holding, ZeroMQ and /metrics.
#include "freefloat/bridge/bridge_service.hpp"
#include "freefloat/bridge/readings_stream.hpp"

#include "bridge_e2e_util.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <zmq.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using ::testing::HasSubstr;

BridgeServiceOptions service_options(const std::string& policy, const std::string& out) {
  BridgeServiceOptions o;
  o.listen = "tcp://127.0.0.1:*";
  o.policy_path = policy;
  o.testbed_path = testbed_path();
  o.run.out_dir = out;
  o.run.mission.max_steps = 40;
  o.run.client.status_timeout = std::chrono::milliseconds(300);
  return o;
}

bool state_becomes(BridgeService& s, const std::string& want,
                   std::chrono::milliseconds timeout = std::chrono::milliseconds(30000)) {
  return eventually([&] { return s.state() == want; }, timeout);
}

// Simulated controllers of robots A and B at the testbed's home positions
// (`adjust_b` changes robot B's before it starts).
struct HomeRobots {
  explicit HomeRobots(const std::function<void(RobotSimOptions&)>& adjust_b = {})
      : tb(load_testbed_config(testbed_path())), a(at(tb.home_A, {})), b(at(tb.home_B, adjust_b)) {}
  static RobotSimOptions at(const JointVector& home,
                            const std::function<void(RobotSimOptions&)>& adjust) {
    RobotSimOptions o = sim_options();
    o.initial = home;
    if (adjust) adjust(o);
    return o;
  }
  TestbedConfig tb;
  RobotSim a, b;
};

// The live-readings tests' payload on robot B's sensor and the target it carries.
Payload readings_payload() {
  Payload payload;
  payload.mass = 3.0;
  payload.cog = Eigen::Vector3d(0.0, 0.0, 0.1);
  payload.bias_force = Eigen::Vector3d(0.5, -0.2, 1.0);
  return payload;
}
TargetBody readings_target() {
  TargetBody body;
  body.mass = 12.0;
  body.inertia = Eigen::Vector3d(0.4, 0.5, 0.6).asDiagonal();
  return body;
}

TEST(BridgeService, RequestsAreValidatedAndObservationsKept) {
  const TempDir dir("svc-api");
  BridgeServiceOptions o = service_options("", dir.path);
  BridgeService svc(o);
  EXPECT_EQ(svc.state(), "idle");
  EXPECT_THAT(svc.handle("not json"), HasSubstr("not valid JSON"));
  EXPECT_THAT(svc.handle("[1,2]"), HasSubstr("a request is a JSON object with \\\"op\\\""));
  EXPECT_THAT(svc.handle(R"({"op":"fly"})"), HasSubstr("unknown op 'fly'"));
  EXPECT_THAT(svc.handle(R"({"op":"observe","target_pose":[1,2,3]})"),
              HasSubstr("array of six numbers"));
  EXPECT_THAT(svc.handle(R"({"op":"observe","target_pose":[1,2,3,0,0,"x"]})"),
              HasSubstr("target_pose[5] is not a finite number"));
  EXPECT_THAT(svc.handle(R"({"op":"observe","target_pose":[1.095,0.151,0.6384,0,0,0]})"),
              HasSubstr(R"("observations":1,"ok":true)"));
  const std::string st = svc.handle(R"({"op":"status"})");
  EXPECT_THAT(st, HasSubstr(R"("last_observation":[1.095,0.151,0.6384,0.0,0.0,0.0])"));
  EXPECT_THAT(st, HasSubstr(R"("policy":null)"));
  // No policy loaded: a mission is refused, with what to do.
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr("no policy loaded"));
  EXPECT_THAT(svc.handle(R"({"op":"abort"})"), HasSubstr("nothing to abort"));
  // No --policy and no --policy-dir: nothing may be loaded over the socket.
  EXPECT_THAT(svc.handle(R"({"op":"load_policy","path":"/nonexistent.pb"})"),
              HasSubstr("load_policy is off"));
  EXPECT_THAT(svc.handle(R"({"op":"pull_policy"})"), HasSubstr("no learner configured"));
  EXPECT_EQ(svc.state(), "idle");
}

TEST(BridgeService, DryRunMissionGoesPlanningToIdleWithAResult) {
  const TempDir dir("svc-dry");
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.dry_run = true;
  BridgeService svc(o);
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr("no target pose"));
  const std::string r = svc.handle(R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0]})");
  EXPECT_THAT(r, HasSubstr(R"("mission":1)"));
  EXPECT_THAT(r, HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "idle"));
  const std::string st = svc.handle(R"({"op":"status"})");
  EXPECT_THAT(st, HasSubstr(R"("dry_run":true)"));
  EXPECT_THAT(st, HasSubstr(R"("stage":"done")"));
  EXPECT_TRUE(std::filesystem::exists(dir.path + "/mission-1/robot_a_joints.csv"));
}

TEST(BridgeService, RefusesASecondMissionWhileStreamingThenCompletes) {
  const TempDir dir("svc-stream");
  HomeRobots robots;
  RobotSim &a = robots.a, &b = robots.b;
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.robot_a = a.url();
  o.run.robot_b = b.url();
  o.metrics_port = 0;
  BridgeService svc(o);
  svc.handle(R"({"op":"observe","target_pose":[1.095,0.151,0.6384,0,0,0]})");
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "streaming"));
  const std::string refused = svc.handle(R"({"op":"mission"})");
  EXPECT_THAT(refused, HasSubstr("one mission at a time"));
  EXPECT_THAT(refused, HasSubstr(R"("state":"streaming")"));
  EXPECT_THAT(svc.handle(R"({"op":"load_policy","path":"x.pb"})"),
              HasSubstr("refused while a mission runs"));
  ASSERT_TRUE(state_becomes(svc, "idle"));
  EXPECT_THAT(svc.handle(R"({"op":"status"})"), HasSubstr(R"("stage":"done")"));
  EXPECT_TRUE(a.alarms().empty());
  EXPECT_TRUE(b.alarms().empty());
  EXPECT_EQ(a.sessions_completed(), 1U);
  EXPECT_EQ(b.sessions_completed(), 1U);
  // A second mission after the first one is accepted.
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr(R"("mission":2)"));
  ASSERT_TRUE(state_becomes(svc, "idle"));
  EXPECT_EQ(a.sessions_completed(), 2U);

  // Prometheus metrics over HTTP.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(svc.metrics_port());
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string req = "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_EQ(::send(fd, req.data(), req.size(), 0), static_cast<ssize_t>(req.size()));
  std::string body;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) body.append(buf, std::size_t(n));
  ::close(fd);
  EXPECT_THAT(body, HasSubstr("freefloat_bridge_state{state=\"idle\"} 1"));
  EXPECT_THAT(body, HasSubstr("freefloat_bridge_missions_total{result=\"done\"} 2"));
  EXPECT_THAT(body, HasSubstr("freefloat_bridge_missions_refused_total 1"));
  EXPECT_THAT(body, HasSubstr("freefloat_bridge_last_mission_success 1"));
}

// The compose `hil` service binds its metrics on 0.0.0.0: --allow-remote
// covers that socket as it covers --listen, and without it the refusal
// names the flag that exists.
TEST(BridgeService, AllowRemoteCoversTheMetricsSocketToo) {
  const TempDir dir("svc-metrics-remote");
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.metrics_host = "0.0.0.0";
  o.metrics_port = 0;
  EXPECT_THAT([&] { BridgeService svc(o); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("--allow-remote")));
  o.allow_remote = true;
  BridgeService svc(o);
  EXPECT_GT(svc.metrics_port(), 0);
}

TEST(BridgeService, AFaultIsReportedKeptAndNeverRetried) {
  const TempDir dir("svc-fault");
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  UdpSocket nobody("127.0.0.1", 0);  // robot A does not answer
  const TestbedConfig tb = load_testbed_config(testbed_path());
  RobotSimOptions sb = sim_options();
  sb.initial = tb.home_B;
  RobotSim b(sb);
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.robot_a = "udp://127.0.0.1:" + std::to_string(nobody.local_port());
  o.run.robot_b = b.url();
  o.run.client.connect_timeout = std::chrono::milliseconds(300);
  BridgeService svc(o);
  svc.handle(R"({"op":"observe","target_pose":[1.095,0.151,0.6384,0,0,0]})");
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "fault"));
  const std::string st = svc.handle(R"({"op":"status"})");
  EXPECT_THAT(st, HasSubstr(R"("stage":"probe")"));
  EXPECT_THAT(st, HasSubstr("robot A"));
  EXPECT_THAT(st, HasSubstr("did not answer the limit request"));
  EXPECT_THAT(svc.handle(R"({"op":"mission"})"), HasSubstr("in fault"));
  EXPECT_EQ(b.commands_accepted(), 0U);  // nothing moved
  // A fault is cleared from this machine or by an operator's key, not by
  // any remote client.
  const transport::RequestOrigin remote{"192.0.2.7", ""};
  const std::string refused = svc.handle(R"({"op":"reset"})", remote);
  EXPECT_THAT(refused, HasSubstr("reset refused"));
  EXPECT_THAT(refused, HasSubstr("192.0.2.7"));
  EXPECT_THAT(refused, HasSubstr("--operator-key"));
  EXPECT_EQ(svc.state(), "fault");
  EXPECT_THAT(svc.handle(R"({"op":"reset"})", {"192.0.2.7", "not-an-operator"}),
              HasSubstr("reset refused"));
  EXPECT_THAT(svc.handle(R"({"op":"reset"})"), HasSubstr(R"("state":"idle")"));
}

TEST(BridgeService, OnlyLoopbackPeersOrOperatorKeysMayClearAFault) {
  const std::vector<std::string> operators = {"OPERATOR-KEY"};
  EXPECT_TRUE(may_clear_fault({"127.0.0.1", ""}, operators));
  EXPECT_TRUE(may_clear_fault({"", ""}, {}));
  EXPECT_TRUE(may_clear_fault({"192.0.2.7", "OPERATOR-KEY"}, operators));
  EXPECT_FALSE(may_clear_fault({"192.0.2.7", "OTHER-KEY"}, operators));
  EXPECT_FALSE(may_clear_fault({"192.0.2.7", ""}, operators));
  EXPECT_FALSE(may_clear_fault({"192.0.2.7", ""}, {}));
}

TEST(BridgeService, LoadPolicyReadsOnlyInsideItsSnapshotDirectory) {
  const TempDir dir("svc-policy-dir");
  namespace fs = std::filesystem;
  fs::create_directories(dir.path + "/snapshots/sub");
  fs::create_directories(dir.path + "/elsewhere");
  const std::string first = write_test_policy(dir.path + "/snapshots/p.pb");
  write_test_policy(dir.path + "/snapshots/sub/q.pb");
  const std::string outside = write_test_policy(dir.path + "/elsewhere/x.pb");
  fs::create_symlink(outside, dir.path + "/snapshots/link.pb");
  const std::string snapshots = fs::weakly_canonical(dir.path + "/snapshots").string();

  EXPECT_EQ(policy_file_in(snapshots, "sub/q.pb"), snapshots + "/sub/q.pb");
  EXPECT_EQ(policy_file_in(snapshots, snapshots + "/p.pb"), snapshots + "/p.pb");
  for (const std::string& bad :
       {std::string("../elsewhere/x.pb"), outside, std::string("link.pb"),
        std::string("/etc/passwd"), std::string("sub/../../elsewhere/x.pb"), std::string(".")}) {
    EXPECT_THROW(policy_file_in(snapshots, bad), std::invalid_argument) << bad;
  }
  EXPECT_THROW(policy_file_in("", "p.pb"), std::invalid_argument);

  // --policy alone allows its directory.
  BridgeServiceOptions o = service_options(first, dir.path);
  BridgeService svc(o);
  EXPECT_THAT(svc.handle(R"({"op":"load_policy","path":"sub/q.pb"})"), HasSubstr(R"("ok":true)"));
  EXPECT_THAT(svc.handle(R"({"op":"status"})"), HasSubstr("sub/q.pb"));
  const std::string refused = svc.handle(R"({"op":"load_policy","path":"../elsewhere/x.pb"})");
  EXPECT_THAT(refused, HasSubstr("outside the bridge's snapshot directory"));
  EXPECT_THAT(refused, HasSubstr(R"("ok":false)"));
  EXPECT_THAT(svc.handle(R"({"op":"status"})"), HasSubstr("sub/q.pb"));  // unchanged

  // --policy-dir replaces it; a missing directory is an error at start.
  BridgeServiceOptions d = service_options("", dir.path);
  d.policy_dir = dir.path + "/elsewhere";
  BridgeService other(d);
  EXPECT_THAT(other.handle(R"({"op":"load_policy","path":"x.pb"})"), HasSubstr(R"("ok":true)"));
  d.policy_dir = dir.path + "/missing";
  EXPECT_THROW(BridgeService bad(d), std::invalid_argument);
}

TEST(BridgeService, ControllerAlarmStopsBothRobotsAsAFault) {
  const TempDir dir("svc-alarm");
  // robot B's controller alarms on any real motion...
  HomeRobots robots([](RobotSimOptions& b) { b.limit_scale = 0.001; });
  RobotSim &a = robots.a, &b = robots.b;
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.robot_a = a.url();
  o.run.robot_b = b.url();
  o.run.client.read_limits = false;  // ... which the client does not know
  BridgeService svc(o);
  EXPECT_THAT(svc.handle(R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0]})"),
              HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "fault"));
  ASSERT_FALSE(b.alarms().empty());
  EXPECT_THAT(b.alarms().front().code, ::testing::StartsWith("MOTN-72"));
  EXPECT_TRUE(a.alarms().empty());  // robot A was slowed to rest, not cut off
  const std::string st = svc.handle(R"({"op":"status"})");
  EXPECT_THAT(st, HasSubstr("robot B: the controller left the ready state"));
  EXPECT_TRUE(eventually([&] { return a.state() == SimState::kIdle; }));
}

TEST(BridgeService, AbortHoldsAndServesOverZeroMq) {
  const TempDir dir("svc-abort");
  HomeRobots robots;
  RobotSim &a = robots.a, &b = robots.b;
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.robot_a = a.url();
  o.run.robot_b = b.url();
  o.run.mission.max_steps = 200;
  BridgeService svc(o);
  std::atomic<bool> stop{false};
  std::thread server([&] { svc.serve(stop); });
  void* ctx = zmq_ctx_new();
  void* req = zmq_socket(ctx, ZMQ_REQ);
  int timeout = 5000;
  zmq_setsockopt(req, ZMQ_RCVTIMEO, &timeout, sizeof timeout);
  ASSERT_EQ(zmq_connect(req, svc.endpoint().c_str()), 0);
  auto ask = [&](const std::string& m) {
    zmq_send(req, m.data(), m.size(), 0);
    char buf[65536];
    const int n = zmq_recv(req, buf, sizeof buf, 0);
    return n < 0 ? std::string("(no reply)") : std::string(buf, std::size_t(std::min(n, 65536)));
  };
  EXPECT_THAT(ask(R"({"op":"status"})"), HasSubstr(R"("state":"idle")"));
  EXPECT_THAT(ask(R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0]})"),
              HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "streaming"));
  ASSERT_TRUE(eventually([&] { return a.commands_accepted() > 50; }));
  EXPECT_THAT(ask(R"({"op":"abort"})"), HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "holding"));
  EXPECT_TRUE(a.alarms().empty());
  EXPECT_TRUE(b.alarms().empty());
  const std::string st = ask(R"({"op":"status"})");
  EXPECT_THAT(st, HasSubstr(R"("aborted":true)"));
  EXPECT_THAT(st, HasSubstr(R"("state":"holding")"));
  zmq_close(req);
  zmq_ctx_term(ctx);
  stop.store(true);
  server.join();
}

// A REQ client with its own CURVE key pair (or none) asking once; "(no reply)"
// after the timeout. Raw libzmq, so the test does not lean on the service's
// own transport code for the client side.
std::string ask_once(const std::string& endpoint, const std::string& request,
                     const transport::KeyPair* client, const std::string& server_public,
                     int timeout_ms) {
  void* ctx = zmq_ctx_new();
  void* req = zmq_socket(ctx, ZMQ_REQ);
  zmq_setsockopt(req, ZMQ_RCVTIMEO, &timeout_ms, sizeof timeout_ms);
  const int linger = 0;
  zmq_setsockopt(req, ZMQ_LINGER, &linger, sizeof linger);
  if (client != nullptr) {
    // Z85 keys: 40 characters plus the terminating NUL.
    zmq_setsockopt(req, ZMQ_CURVE_SERVERKEY, server_public.c_str(), 41);
    zmq_setsockopt(req, ZMQ_CURVE_PUBLICKEY, client->public_key.c_str(), 41);
    zmq_setsockopt(req, ZMQ_CURVE_SECRETKEY, client->secret_key.c_str(), 41);
  }
  std::string out = "(no reply)";
  if (zmq_connect(req, endpoint.c_str()) == 0) {
    zmq_send(req, request.data(), request.size(), 0);
    char buf[65536];
    const int n = zmq_recv(req, buf, sizeof buf, 0);
    if (n >= 0) out.assign(buf, std::size_t(std::min(n, 65536)));
  }
  zmq_close(req);
  zmq_ctx_term(ctx);
  return out;
}

TEST(BridgeService, CurveAdmitsOnlyListedClients) {
  if (!transport::curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  const TempDir dir("svc-curve");
  const transport::KeyPair server = transport::generate_keypair();
  const transport::KeyPair listed = transport::generate_keypair();
  const transport::KeyPair unlisted = transport::generate_keypair();
  BridgeServiceOptions o = service_options("", dir.path);
  o.curve = server;
  o.curve_authorized = {listed.public_key};
  BridgeService svc(o);
  std::atomic<bool> stop{false};
  std::thread serving([&] { svc.serve(stop); });
  const std::string status = R"({"op":"status"})";
  EXPECT_THAT(ask_once(svc.endpoint(), status, &listed, server.public_key, 3000),
              HasSubstr(R"("state":"idle")"));
  // Refused in the handshake (ZAP): the request never reaches the service.
  EXPECT_EQ(ask_once(svc.endpoint(), status, &unlisted, server.public_key, 500), "(no reply)");
  EXPECT_EQ(ask_once(svc.endpoint(), status, nullptr, "", 500), "(no reply)");
  // A listed client still works after the refusals.
  EXPECT_THAT(ask_once(svc.endpoint(), status, &listed, server.public_key, 3000),
              HasSubstr(R"("ok":true)"));
  stop.store(true);
  serving.join();

  // Half a CURVE configuration is refused, not silently run open.
  BridgeServiceOptions half = service_options("", dir.path);
  half.curve = server;
  EXPECT_THROW(
      {
        try {
          BridgeService bad(half);
        } catch (const std::invalid_argument& e) {
          EXPECT_THAT(e.what(), HasSubstr("--curve-authorized"));
          throw;
        }
      },
      std::invalid_argument);
}

// Robot B's F/T readings over the socket drive the target's motion in the
// next mission; every bad batch is refused whole, by reason, and kept out.
TEST(BridgeService, LiveReadingsDriveTheTargetsMotionAndBadBatchesAreRefused) {
  const TempDir dir("svc-readings");
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  const Payload payload = readings_payload();
  const TargetBody body = readings_target();
  // A 2 N push along x for 0.2 s, read at 250 Hz.
  const std::vector<MotionSample> truth = scripted_motion(
      body, {{.start_s = 0.05, .end_s = 0.25, .force_lab = Eigen::Vector3d(2.0, 0.0, 0.0)}}, 0.5);
  const std::vector<TimedReading> readings = readings_of(truth, payload, 250.0);
  // The rows as the file format has them (readings_csv), one array each.
  std::vector<std::vector<double>> table;
  {
    std::istringstream csv(readings_csv(readings));
    std::string line;
    std::getline(csv, line);  // header
    while (std::getline(csv, line)) {
      std::vector<double> row;
      std::istringstream cells(line);
      for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
      table.push_back(row);
    }
  }
  ASSERT_EQ(table.size(), readings.size());
  const auto rows = [&](std::size_t from, std::size_t to) {
    nlohmann::json r = nlohmann::json::array();
    for (std::size_t i = from; i < to; ++i) r.push_back(table[i]);
    return nlohmann::json{{"op", "readings"}, {"rows", r}}.dump();
  };

  BridgeServiceOptions none = service_options(policy, dir.path);
  BridgeService plain(none);
  EXPECT_THAT(plain.handle(rows(0, 5)), HasSubstr("no payload"));
  EXPECT_THAT(
      plain.handle(
          R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"readings"})"),
      HasSubstr("no payload configured"));

  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.dry_run = true;
  o.payload = payload;
  o.target_body = body;
  o.readings_max_age_s = 30.0;
  BridgeService svc(o);
  EXPECT_THAT(
      svc.handle(
          R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"readings"})"),
      HasSubstr("no F/T readings received"));
  const std::size_t half = readings.size() / 2;
  EXPECT_THAT(svc.handle(rows(0, half)), HasSubstr(R"("ok":true)"));
  // Refused whole: the same times again, a short row, a non-number, a huge force.
  EXPECT_THAT(svc.handle(rows(0, 3)), HasSubstr("does not follow the last reading"));
  EXPECT_THAT(svc.handle(R"({"op":"readings","rows":[[9,0,0,0,1,2,3,4,5]]})"),
              HasSubstr("row 0 is not an array of ten numbers"));
  EXPECT_THAT(svc.handle(R"({"op":"readings","rows":[[9,0,0,0,1,2,"x",4,5,6]]})"),
              HasSubstr("row 0, column 6 is not a finite number"));
  EXPECT_THAT(svc.handle(R"({"op":"readings","rows":[[9,0,0,0,2000,0,0,0,0,0]]})"),
              HasSubstr("the most a reading may show"));
  EXPECT_THAT(svc.handle(R"({"op":"readings","rows":[]})"), HasSubstr("non-empty array"));
  const std::string second = svc.handle(rows(half, readings.size()));
  EXPECT_THAT(second, HasSubstr(R"("readings":)" + std::to_string(readings.size())));

  const std::string started = svc.handle(
      R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"readings"})");
  ASSERT_THAT(started, HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(state_becomes(svc, "idle"));
  const auto st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
  EXPECT_EQ(st["last_result"]["target_motion"], "disturbance") << st.dump();
  EXPECT_GT(st["last_result"]["target_motion_samples"].get<int>(), 100);
  EXPECT_TRUE(st["last_result"]["ok"].get<bool>()) << st.dump();

  // Stale readings refuse the mission.
  BridgeServiceOptions stale = o;
  stale.readings_max_age_s = 0.05;
  BridgeService late(stale);
  EXPECT_THAT(late.handle(rows(0, 10)), HasSubstr(R"("ok":true)"));
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  EXPECT_THAT(
      late.handle(
          R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"readings"})"),
      HasSubstr("the F/T readings are stale"));
  EXPECT_THAT(
      late.handle(
          R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"wind"})"),
      HasSubstr("target_motion must be"));
}

// The sensor loop over the network: robot B's readings of a scripted push
// arrive as a UDP stream, in real time, while the bridge serves; bad
// datagrams are refused and counted; a mission then moves robot B as the
// push moved the target, streamed to two simulated controllers without an
// alarm.
TEST(BridgeService, ReadingsStreamedOverUdpMoveRobotBAsTheScriptedPushDid) {
  const TempDir dir("svc-readings-udp");
  HomeRobots robots;
  RobotSim &a = robots.a, &b = robots.b;
  const Payload payload = readings_payload();
  TargetBody body = readings_target();
  body.position = Eigen::Vector3d(1.055, 0.0, 1.055);
  // 2 N along y and a small twist, from 0.1 s to 0.3 s: edges on the 250 Hz
  // readings' clock, so the reconstruction equals the script to rounding.
  const std::vector<MotionSample> truth =
      scripted_motion(body,
                      {{.start_s = 0.1,
                        .end_s = 0.3,
                        .force_lab = Eigen::Vector3d(0.0, 2.0, 0.0),
                        .moment_body = Eigen::Vector3d(0.0, 0.0, 0.01)}},
                      1.2);
  const std::vector<TimedReading> readings = readings_of(truth, payload, 250.0);

  const std::string policy = write_test_policy(dir.path + "/p.pb");
  BridgeServiceOptions o = service_options(policy, dir.path);
  o.run.robot_a = a.url();
  o.run.robot_b = b.url();
  o.payload = payload;
  o.target_body = body;
  o.readings_max_age_s = 30.0;
  o.readings_udp = "udp://127.0.0.1:0";
  o.metrics_port = 0;
  BridgeService svc(o);
  ASSERT_NE(svc.readings_port(), 0);
  std::atomic<bool> stop{false};
  std::thread serving([&] { svc.serve(stop); });
  const UdpPeer bridge = resolve_udp_peer("udp://127.0.0.1:" + std::to_string(svc.readings_port()));

  // Refused whole and counted, nothing kept: not numbers, nine fields, NaN, a huge force.
  UdpSocket sender("127.0.0.1", 0);
  for (const std::string bad : {"hello", "0.001,0,0,0,1,2,3,4,5", "0.001,0,0,0,nan,0,0,0,0,0",
                                "0.001,0,0,0,5000,0,0,0,0,0"}) {
    sender.send_to(bridge,
                   std::span(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size()));
  }
  ASSERT_TRUE(eventually(
      [&] {
        const auto st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
        return st["readings"]["datagrams"].get<int>() == 4;
      },
      std::chrono::milliseconds(5000)));
  auto st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
  EXPECT_EQ(st["readings"]["kept"].get<int>(), 0) << st.dump();
  EXPECT_THAT(st["readings"]["last_refusal"].get<std::string>(), HasSubstr("the most a reading"));

  {
    ReadingsStreamer stream(bridge, readings);  // real time: 1.2 s
    stream.wait();
    EXPECT_EQ(stream.sent(), readings.size());
  }
  ASSERT_TRUE(eventually(
      [&] {
        st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
        return st["readings"]["kept"].get<std::size_t>() == readings.size();
      },
      std::chrono::milliseconds(5000)))
      << st.dump();

  ASSERT_THAT(
      svc.handle(
          R"({"op":"mission","target_pose":[1.095,0.151,0.6384,0,0,0],"target_motion":"readings"})"),
      HasSubstr(R"("ok":true)"));
  ASSERT_TRUE(
      eventually([&] { return svc.state() == "streaming"; }, std::chrono::milliseconds(30000)));
  ASSERT_TRUE(state_becomes(svc, "idle"));
  stop = true;
  serving.join();
  st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
  EXPECT_TRUE(st["last_result"]["ok"].get<bool>()) << st.dump();
  EXPECT_EQ(st["last_result"]["target_motion"], "disturbance") << st.dump();
  EXPECT_TRUE(a.alarms().empty());
  EXPECT_TRUE(b.alarms().empty());
  EXPECT_EQ(b.sessions_completed(), 1U);

  // Robot B's target in the planned mission moved as the script did.
  std::ifstream sim(dir.path + "/mission-1/simulation.csv");
  ASSERT_TRUE(sim.good()) << "no simulation.csv in " << dir.path << "/mission-1";
  std::string line;
  std::getline(sim, line);  // header: step,t_s,ee_x..ee_qz,target_x,...
  double worst = 0.0, moved = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  for (int k = 0; std::getline(sim, line); ++k) {
    std::vector<double> cells;
    std::istringstream in(line);
    for (std::string c; std::getline(in, c, ',');) cells.push_back(std::stod(c));
    ASSERT_GE(cells.size(), 12u);
    const double t = cells[1];
    const Eigen::Vector3d target(cells[9], cells[10], cells[11]);
    if (k == 0) first = target;
    if (t > truth.back().t) break;
    const Eigen::Vector3d want = motion_pose_at(truth, t).translation() - truth.front().position;
    worst = std::max(worst, ((target - first) - want).norm());
    moved = std::max(moved, want.norm());
  }
  EXPECT_GT(moved, 0.005);  // 2 N on 12 kg for 0.2 s: ~8 mm by 1.2 s
  EXPECT_LT(worst, 1e-5) << "the mission's target left the scripted motion by " << worst << " m";
}

}  // namespace
}  // namespace freefloat::bridge
