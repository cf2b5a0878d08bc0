#include "freefloat/transport/endpoints.hpp"
#include "freefloat/common/address.hpp"

#include <gtest/gtest.h>
#include <zmq_addon.hpp>

#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>

namespace freefloat::transport {
namespace {

using common::Address;
using common::parse_address;
using common::parse_connect_address;
using common::require_local_unless_allowed;
using common::Scheme;

using std::chrono::milliseconds;

TEST(Address, ParsesEveryForm) {
  Address a = parse_address("tcp://127.0.0.1:5555");
  EXPECT_EQ(a.scheme, Scheme::kTcp);
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 5555);
  EXPECT_EQ(a.to_string(), "tcp://127.0.0.1:5555");
  EXPECT_TRUE(a.is_local());
  EXPECT_EQ(parse_address("5556").to_string(), "tcp://127.0.0.1:5556");
  Address v6 = parse_address("tcp://[::1]:7000");
  EXPECT_EQ(v6.host, "::1");
  EXPECT_EQ(v6.to_string(), "tcp://[::1]:7000");
  EXPECT_TRUE(v6.is_local());
  EXPECT_TRUE(parse_address("tcp://localhost:1").is_local());
  EXPECT_FALSE(parse_address("tcp://10.0.0.2:5555").is_local());
  EXPECT_FALSE(parse_address("tcp://learner.cluster:5555").is_local());
  EXPECT_FALSE(parse_address("tcp://*:5555").is_local());
  Address eph = parse_address("tcp://127.0.0.1:*");
  EXPECT_EQ(eph.port, 0);
  EXPECT_TRUE(eph.is_wildcard());
  EXPECT_EQ(parse_address("ipc:///tmp/ff.sock").path, "/tmp/ff.sock");
  EXPECT_TRUE(parse_address("ipc:///tmp/ff.sock").is_local());
  EXPECT_EQ(parse_address("inproc://weights").to_string(), "inproc://weights");
}

TEST(Address, RejectsBadFormsWithAnActionableMessage) {
  for (const char* bad : {"", "127.0.0.1:5555", "udp://127.0.0.1:1", "tcp://127.0.0.1",
                          "tcp://127.0.0.1:0", "tcp://127.0.0.1:65536", "tcp://127.0.0.1:55x",
                          "tcp://::1:5555", "tcp://[::zz]:5555", "tcp://[::1]5555", "tcp://:5555",
                          "tcp://bad host:1", "ipc://", "inproc://", "0", "99999"}) {
    try {
      parse_address(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(std::string("'") + bad + "'"), std::string::npos) << msg;
      EXPECT_NE(msg.find("tcp://HOST:PORT"), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(parse_connect_address("tcp://*:5555"), std::invalid_argument);
  EXPECT_THROW(parse_connect_address("tcp://127.0.0.1:*"), std::invalid_argument);
}

TEST(Address, NonLoopbackBindNeedsOptIn) {
  EXPECT_NO_THROW(require_local_unless_allowed(parse_address("5555"), false, "--allow-remote"));
  try {
    require_local_unless_allowed(parse_address("tcp://*:5555"), false, "--allow-remote");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--allow-remote"), std::string::npos);
  }
  EXPECT_NO_THROW(require_local_unless_allowed(parse_address("tcp://*:5555"), true, "x"));
  Context ctx;
  EXPECT_THROW(PullReceiver(ctx, "tcp://0.0.0.0:*"), std::invalid_argument);
}

TEST(PushPull, DeliversInOrderOverLoopbackTcp) {
  Context ctx;
  PullReceiver pull(ctx, "tcp://127.0.0.1:*");
  ASSERT_EQ(pull.endpoint().rfind("tcp://127.0.0.1:", 0), 0u) << pull.endpoint();
  PushSender push(ctx, pull.endpoint());
  for (int i = 0; i < 200; ++i) {
    ASSERT_EQ(push.send("frame " + std::to_string(i), milliseconds(2000)), SendResult::kSent);
  }
  for (int i = 0; i < 200; ++i) {
    auto f = pull.receive(milliseconds(2000));
    ASSERT_TRUE(f) << "frame " << i << " missing";
    EXPECT_EQ(*f, "frame " + std::to_string(i));
  }
  EXPECT_FALSE(pull.receive(milliseconds(0)));
}

TEST(PushPull, UnreachableLearnerWouldBlockInsteadOfQueueing) {
  Context ctx;
  std::string endpoint;
  {
    // zmq_close is asynchronous; only the end of a context guarantees the
    // listener is gone, leaving a port that nobody holds.
    Context other;
    endpoint = PullReceiver(other, "tcp://127.0.0.1:*").endpoint();
  }
  PushSender push(ctx, endpoint);
  EXPECT_EQ(push.try_send("x"), SendResult::kWouldBlock);
  EXPECT_EQ(push.send("x", milliseconds(50)), SendResult::kWouldBlock);
}

TEST(PushPull, HighWaterMarkBoundsWhatAStalledLearnerHolds) {
  Context ctx;
  SocketOptions o;
  o.send_hwm = 10;
  o.recv_hwm = 10;
  PullReceiver pull(ctx, "inproc://ingest-hwm", o);
  PushSender push(ctx, "inproc://ingest-hwm", o);
  int sent = 0;
  while (sent < 10000 && push.try_send("payload") == SendResult::kSent) ++sent;
  EXPECT_GT(sent, 0);
  EXPECT_LE(sent, 40);  // both queues full, then "would block"
  // Nothing was lost, and once the learner drains its queue there is room again
  // (ZeroMQ reopens a full pipe after the reader consumed a low-water batch).
  int received = 0;
  while (pull.receive(milliseconds(50))) ++received;
  EXPECT_EQ(received, sent);
  EXPECT_EQ(push.send("more", milliseconds(1000)), SendResult::kSent);
}

TEST(PushPull, AFrameAboveTheLimitClosesItsSendersConnectionAndIsCounted) {
  Context ctx;
  SocketOptions o;
  o.max_message_bytes = 1000;
  PullReceiver pull(ctx, "tcp://127.0.0.1:*", o);
  PushSender oversized(ctx, pull.endpoint());
  PushSender honest(ctx, pull.endpoint());
  ASSERT_EQ(honest.send("small", milliseconds(2000)), SendResult::kSent);
  const auto f = pull.receive(milliseconds(2000));
  ASSERT_TRUE(f);
  EXPECT_EQ(*f, "small");
  ASSERT_EQ(oversized.send(std::string(10000, 'x'), milliseconds(2000)), SendResult::kSent);
  ConnectionCounts c;
  for (int i = 0; i < 200 && c.closed == 0; ++i) {
    EXPECT_FALSE(pull.receive(milliseconds(10))) << "the oversized frame was delivered";
    c = pull.connections();
  }
  EXPECT_GE(c.accepted, 2u);  // the closed sender may already have reconnected
  EXPECT_GE(c.closed, 1u);
  // The honest sender's connection is untouched.
  ASSERT_EQ(honest.send("still here", milliseconds(2000)), SendResult::kSent);
  const auto g = pull.receive(milliseconds(2000));
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, "still here");
}

TEST(PubSub, NewestOnlySubscriberSeesTheLatestWeights) {
  Context ctx;
  Publisher pub(ctx, "tcp://127.0.0.1:*");
  Subscriber sub(ctx, pub.endpoint(), /*newest_only=*/true);
  // Slow joiner: publish probes until the subscription has propagated.
  bool joined = false;
  for (int i = 0; i < 200 && !joined; ++i) {
    pub.publish("probe");
    joined = sub.receive(milliseconds(10)).has_value();
  }
  ASSERT_TRUE(joined);
  while (sub.receive(milliseconds(20))) {
  }
  for (int v = 1; v <= 50; ++v) pub.publish("weights v" + std::to_string(v));
  std::this_thread::sleep_for(milliseconds(200));
  auto newest = sub.receive(milliseconds(1000));
  ASSERT_TRUE(newest);
  EXPECT_EQ(*newest, "weights v50");
  EXPECT_FALSE(sub.receive(milliseconds(50)));
}

TEST(ReqRep, RoundTripAndHandlerExceptionsKeepTheServerUsable) {
  Context ctx;
  ReplyServer server(ctx, "tcp://127.0.0.1:*");
  std::atomic<bool> stop{false};
  std::thread t([&] {
    while (!stop) {
      try {
        server.serve_once(
            [](std::string_view req, std::string& rep) {
              if (req == "boom") throw std::runtime_error("handler failed");
              rep = "echo " + std::string(req);
            },
            milliseconds(20));
      } catch (const std::runtime_error&) {
      }
    }
  });
  RequestClient client(ctx, server.endpoint(), {milliseconds(2000), 1, {}});
  auto r = client.request("hello");
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, "echo hello");
  auto empty = client.request("boom");
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
  r = client.request("again");
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, "echo again");
  EXPECT_EQ(client.retries(), 0u);
  stop = true;
  t.join();
}

// The lazy-pirate pattern: a server that swallows the first request leaves a
// plain REQ socket stuck forever; the client recreates it and resends.
TEST(ReqRep, LazyPirateRecoversFromALostReply) {
  Context ctx;
  zmq::socket_t router(ctx.native(), zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  router.bind("tcp://127.0.0.1:*");
  const std::string endpoint = router.get(zmq::sockopt::last_endpoint);
  std::thread t([&] {
    for (int n = 0; n < 2; ++n) {
      std::vector<zmq::message_t> parts;  // identity, empty, body
      (void)zmq::recv_multipart(router, std::back_inserter(parts));
      if (n == 0) continue;  // lost
      std::array<zmq::const_buffer, 3> reply{zmq::buffer(parts[0].data(), parts[0].size()),
                                             zmq::const_buffer(), zmq::str_buffer("second")};
      zmq::send_multipart(router, reply);
    }
  });
  RequestClient client(ctx, endpoint, {milliseconds(150), 3, {}});
  auto r = client.request("status?");
  t.join();
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, "second");
  EXPECT_EQ(client.retries(), 1u);
}

TEST(ReqRep, GivesUpAfterAllAttemptsAndWorksOnceTheServerIsBack) {
  Context ctx;
  std::string endpoint;
  {
    Context other;  // see UnreachableLearnerWouldBlockInsteadOfQueueing
    endpoint = ReplyServer(other, "tcp://127.0.0.1:*").endpoint();
  }
  RequestClient client(ctx, endpoint, {milliseconds(50), 2, {}});
  EXPECT_FALSE(client.request("anyone?"));
  EXPECT_EQ(client.retries(), 2u);
  ReplyServer server(ctx, endpoint);
  std::thread t([&] {
    server.serve_once([](std::string_view, std::string& rep) { rep = "back"; }, milliseconds(3000));
  });
  RequestClient patient(ctx, endpoint, {milliseconds(500), 4, {}});
  auto r = patient.request("anyone?");
  t.join();
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, "back");
}

TEST(RequestClient, RejectsBadOptions) {
  Context ctx;
  EXPECT_THROW(RequestClient(ctx, "tcp://127.0.0.1:1", {milliseconds(100), 0, {}}),
               std::invalid_argument);
  EXPECT_THROW(RequestClient(ctx, "tcp://127.0.0.1:*"), std::invalid_argument);
}

TEST(Address, RemoteAccessNeedsCurveOrInsecure) {
  EXPECT_NO_THROW(common::require_curve_for_remote("learner", false, false, false));
  EXPECT_NO_THROW(common::require_curve_for_remote("learner", true, true, false));
  EXPECT_NO_THROW(common::require_curve_for_remote("learner", true, false, true));
  try {
    common::require_curve_for_remote("learner", true, false, false);
    FAIL() << "an open remote bind was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--curve-server-key"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--insecure"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace freefloat::transport
