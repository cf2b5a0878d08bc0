#include "freefloat/transport/curve.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace freefloat::transport {
namespace {

using std::chrono::milliseconds;

std::string temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("freefloat-curve-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir.string();
}

TEST(Curve, KeyFilesRoundTripWithOwnerOnlySecret) {
  ASSERT_TRUE(curve_available());
  const std::string dir = temp_dir("files");
  const KeyPair k = generate_keypair();
  EXPECT_TRUE(is_z85_key(k.public_key));
  EXPECT_TRUE(is_z85_key(k.secret_key));
  EXPECT_NE(k.public_key, k.secret_key);
  write_keypair(k, dir, "learner");
  struct stat st {};
  ASSERT_EQ(::stat((dir + "/learner.secret").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const KeyPair back = read_keypair(dir + "/learner.secret");
  EXPECT_EQ(back.secret_key, k.secret_key);
  EXPECT_EQ(back.public_key, k.public_key);  // derived from the secret
  EXPECT_EQ(read_public_key(dir + "/learner.public"), k.public_key);

  // Never clobbers a secret by accident.
  EXPECT_THROW(write_keypair(generate_keypair(), dir, "learner"), std::runtime_error);
  write_keypair(generate_keypair(), dir, "learner", /*overwrite=*/true);
  EXPECT_NE(read_keypair(dir + "/learner.secret").secret_key, k.secret_key);

  // A secret others can read is refused, naming the fix.
  ::chmod((dir + "/learner.secret").c_str(), 0640);
  try {
    read_keypair(dir + "/learner.secret");
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("chmod 600"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(Curve, ClientKeysComeInPairsNamingTheMissingFlag) {
  ASSERT_TRUE(curve_available());
  const std::string dir = temp_dir("client-pair");
  const KeyPair client = generate_keypair(), server = generate_keypair();
  write_keypair(client, dir, "actor");
  write_keypair(server, dir, "learner");
  EXPECT_FALSE(read_client_keys("", "").has_value());
  const auto keys = read_client_keys(dir + "/actor.secret", dir + "/learner.public");
  ASSERT_TRUE(keys.has_value());
  EXPECT_EQ(keys->keys.secret_key, client.secret_key);
  EXPECT_EQ(keys->server_public_key, server.public_key);
  try {
    read_client_keys(dir + "/actor.secret", "", "--learner-curve-client-key",
                     "--learner-curve-server-key");
    ADD_FAILURE() << "half a pair was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs both --learner-curve-client-key"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("got only --learner-curve-client-key"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(read_client_keys("", dir + "/learner.public"), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

TEST(Curve, KeyListSkipsCommentsAndNamesBadLines) {
  const std::string dir = temp_dir("list");
  std::filesystem::create_directories(dir);
  const KeyPair a = generate_keypair(), b = generate_keypair();
  {
    std::ofstream f(dir + "/allowed.txt");
    f << "# actors of run 7\n" << a.public_key << "\n\n  " << b.public_key << "  \n";
  }
  const auto keys = read_key_list(dir + "/allowed.txt");
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[0], a.public_key);
  EXPECT_EQ(keys[1], b.public_key);
  {
    std::ofstream f(dir + "/bad.txt");
    f << a.public_key << "\nnot-a-key\n";
  }
  try {
    read_key_list(dir + "/bad.txt");
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_public_key(dir + "/bad.txt"), std::runtime_error);
  EXPECT_THROW(read_public_key(dir + "/missing"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

struct CurveCluster {
  KeyPair server = generate_keypair();
  KeyPair listed = generate_keypair();
  KeyPair unlisted = generate_keypair();
  Context ctx;
  ZapHandler zap{ctx, {listed.public_key}};

  SocketOptions server_options() const {
    SocketOptions o;
    o.curve_server = CurveServerKeys{server};
    return o;
  }
  SocketOptions client_options(const KeyPair& keys) const {
    SocketOptions o;
    o.curve_client = CurveClientKeys{keys, server.public_key};
    return o;
  }
};

// The request channel tells its handler who asked: the peer's address and,
// under CURVE, the client's public key (the bridge's operator check).
TEST(Curve, ARequestsOriginCarriesThePeerAddressAndTheClientsKey) {
  if (!curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  CurveCluster c;
  ReplyServer server(c.ctx, "tcp://127.0.0.1:*", c.server_options());
  RequestOrigin seen;
  std::atomic<bool> stop{false};
  std::thread t([&] {
    while (!stop) {
      server.serve_once(ReplyServer::OriginHandler(
                            [&](std::string_view, const RequestOrigin& origin, std::string& reply) {
                              seen = origin;
                              reply = "ok";
                            }),
                        std::chrono::milliseconds(20));
    }
  });
  RequestClient client(c.ctx, server.endpoint(),
                       {std::chrono::milliseconds(3000), 1, c.client_options(c.listed)});
  ASSERT_TRUE(client.request("who"));
  stop = true;
  t.join();
  EXPECT_EQ(seen.peer_address, "127.0.0.1");
  EXPECT_EQ(seen.user_id, c.listed.public_key);
  EXPECT_TRUE(seen.local());
}

TEST(RequestOriginTest, LocalMeansLoopbackOrNoAddress) {
  EXPECT_TRUE((RequestOrigin{"127.0.0.1", ""}).local());
  EXPECT_TRUE((RequestOrigin{"127.8.9.1", ""}).local());
  EXPECT_TRUE((RequestOrigin{"::1", ""}).local());
  EXPECT_TRUE((RequestOrigin{"", ""}).local());  // ipc, inproc
  EXPECT_FALSE((RequestOrigin{"192.0.2.7", ""}).local());
  EXPECT_FALSE((RequestOrigin{"1270.0.0.1", ""}).local());
  EXPECT_FALSE((RequestOrigin{"::ffff:192.0.2.7", ""}).local());
}

TEST(Curve, ZapAdmitsListedActorsOnlyOnIngest) {
  CurveCluster c;
  PullReceiver ingest(c.ctx, "tcp://127.0.0.1:*", c.server_options());
  PushSender intruder(c.ctx, ingest.endpoint(), c.client_options(c.unlisted));
  PushSender plain(c.ctx, ingest.endpoint());  // no CURVE at all
  PushSender actor(c.ctx, ingest.endpoint(), c.client_options(c.listed));

  ASSERT_EQ(actor.send("from listed actor", milliseconds(3000)), SendResult::kSent);
  auto f = ingest.receive(milliseconds(3000));
  ASSERT_TRUE(f);
  EXPECT_EQ(*f, "from listed actor");

  // The others never get a pipe: their sends would block, nothing arrives.
  EXPECT_EQ(intruder.send("from intruder", milliseconds(300)), SendResult::kWouldBlock);
  EXPECT_EQ(plain.send("from plain", milliseconds(300)), SendResult::kWouldBlock);
  EXPECT_FALSE(ingest.receive(milliseconds(300)));
  EXPECT_GE(c.zap.admitted(), 1u);
  EXPECT_GE(c.zap.denied(), 1u);
}

TEST(Curve, UnlistedSubscriberGetsNoWeights) {
  CurveCluster c;
  Publisher pub(c.ctx, "tcp://127.0.0.1:*", c.server_options());
  Subscriber good(c.ctx, pub.endpoint(), true, c.client_options(c.listed));
  Subscriber bad(c.ctx, pub.endpoint(), true, c.client_options(c.unlisted));
  bool got = false;
  for (int i = 0; i < 300 && !got; ++i) {
    pub.publish("weights v1");
    got = good.receive(milliseconds(10)).has_value();
  }
  ASSERT_TRUE(got);
  for (int i = 0; i < 20; ++i) pub.publish("weights v2");
  EXPECT_FALSE(bad.receive(milliseconds(300)));
  EXPECT_GE(c.zap.denied(), 1u);
}

TEST(Curve, OneZapHandlerPerContextAndRoleChecks) {
  Context ctx;
  ZapHandler first(ctx, {});
  EXPECT_THROW(ZapHandler(ctx, {}), std::runtime_error);
  EXPECT_THROW(ZapHandler(ctx, {"short"}), std::invalid_argument);
  SocketOptions wrong;
  wrong.curve_client = CurveClientKeys{generate_keypair(), generate_keypair().public_key};
  EXPECT_THROW(PullReceiver(ctx, "tcp://127.0.0.1:*", wrong), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::transport
