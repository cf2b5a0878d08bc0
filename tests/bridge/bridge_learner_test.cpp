// `bridge serve --learner` against a learner that runs CURVE
// (docs/bridge.md "Service"): a real `freefloat learner` (CURVE server, ZAP
// allow-list) fed by a CURVE actor until it writes a snapshot, then the
// bridge pulls it with the listed client key, in process and through the
// CLI flags, and reports its version; with an unlisted key, or none, it gets
// nothing and says so within the bounded timeout. The flag checks need no
// learner.
#include "freefloat/bridge/bridge_service.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/transport/curve.hpp"

#include "../support/child_process.hpp"
#include "../support/tiny_run_config.hpp"
#include "bridge_e2e_util.hpp"

#include <signal.h>
#include <sys/stat.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;
using namespace std::chrono_literals;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

// The services tests' tiny run, with a snapshot every 400 env steps so that
// one exists within seconds.
const std::string kTinyConfig = testing_support::tiny_run_config(400, 5);

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

using Child = testing_support::ChildProcess;

BridgeServiceOptions pulling(const std::string& learner, const std::string& out) {
  BridgeServiceOptions o;
  o.listen = "tcp://127.0.0.1:*";
  o.learner = learner;
  o.policy_path = out;  // absent: pulled at start and written here
  o.testbed_path = testbed_path();
  o.run.dry_run = true;
  o.learner_timeout = 300ms;
  return o;
}

TEST(BridgeServeLearner, PullsFromACurveLearnerWithAListedKeyOnly) {
  if (!transport::curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  const TempDir dir("bridge-curve-learner");
  const std::string keys = dir.path + "/keys";
  const transport::KeyPair learner_keys = transport::generate_keypair();
  const transport::KeyPair bridge_keys = transport::generate_keypair();
  const transport::KeyPair actor_keys = transport::generate_keypair();
  const transport::KeyPair stranger_keys = transport::generate_keypair();
  transport::write_keypair(learner_keys, keys, "learner");
  transport::write_keypair(bridge_keys, keys, "bridge");
  transport::write_keypair(actor_keys, keys, "actor");
  transport::write_keypair(stranger_keys, keys, "stranger");
  const std::string allow = dir.path + "/authorized.txt";
  std::ofstream(allow) << "# the actor and the bridge\n"
                       << actor_keys.public_key << "\n"
                       << bridge_keys.public_key << "\n";
  const std::string config = dir.path + "/tiny.yaml";
  std::ofstream(config) << kTinyConfig;
  const std::string run = dir.path + "/run";

  Child learner(
      {"learner", "--config", config, "--run-dir", run, "--ingest", "tcp://127.0.0.1:*",
       "--broadcast", "tcp://127.0.0.1:*", "--requests", "tcp://127.0.0.1:*", "--publish-every",
       "20", "--curve-server-key", keys + "/learner.secret", "--curve-authorized", allow},
      dir.path + "/learner.log");
  ASSERT_TRUE(eventually([&] { return fs::exists(run + "/endpoints.json"); }, 30000ms))
      << learner.log();
  const auto ep = nlohmann::json::parse(read_text(run + "/endpoints.json"));
  const std::string requests = ep.at("requests").get<std::string>();
  {
    Child actor({"actor", "--ingest", ep.at("ingest").get<std::string>(), "--broadcast",
                 ep.at("broadcast").get<std::string>(), "--requests", requests, "--id", "0",
                 "--envs", "2", "--batch", "32", "--curve-client-key", keys + "/actor.secret",
                 "--curve-server-key", keys + "/learner.public"},
                dir.path + "/actor.log");
    ASSERT_TRUE(eventually([&] { return fs::exists(run + "/snapshots/latest"); }, 90000ms))
        << learner.log() << actor.log();
  }  // no more env steps: once the learner has used up what it holds, its newest stays the newest
  // A slow (sanitizer) build may still be training on frames queued before the
  // actor left: wait until the newest version holds for a second.
  std::uint64_t newest = 0;
  for (int still = 0, i = 0; still < 4 && i < 120; ++i) {
    std::this_thread::sleep_for(250ms);
    const std::uint64_t v =
        policy::load_snapshot(run + "/snapshots/latest").metadata.policy_version;
    still = v == newest ? still + 1 : 0;
    newest = v;
  }
  ASSERT_GT(newest, 0U);

  // 1. In process, the listed key: the newest snapshot, its version reported.
  {
    BridgeServiceOptions o = pulling(requests, dir.path + "/pulled.pb");
    o.learner_curve = transport::CurveClientKeys{bridge_keys, learner_keys.public_key};
    BridgeService svc(o);
    const auto st = nlohmann::json::parse(svc.handle(R"({"op":"status"})"));
    EXPECT_EQ(st.at("policy_version").get<std::uint64_t>(), newest) << st.dump();
    EXPECT_THAT(st.at("policy").get<std::string>(),
                HasSubstr("(version " + std::to_string(newest) + " from " + requests + ")"));
    EXPECT_EQ(policy::load_snapshot(dir.path + "/pulled.pb").metadata.policy_version, newest);
    // pull_policy on request works the same way.
    EXPECT_THAT(svc.handle(R"({"op":"pull_policy"})"), HasSubstr(R"("ok":true)"));
  }

  // 2. In process, an unlisted key, and no key at all: nothing, a clear
  //    error, within the bounded timeout (3 x 300 ms and the connects).
  for (const bool with_key : {true, false}) {
    SCOPED_TRACE(with_key ? "unlisted key" : "no key");
    BridgeServiceOptions o = pulling(requests, dir.path + "/refused.pb");
    if (with_key)
      o.learner_curve = transport::CurveClientKeys{stranger_keys, learner_keys.public_key};
    const auto t0 = std::chrono::steady_clock::now();
    try {
      BridgeService svc(o);
      FAIL() << "a learner that does not admit this bridge handed it a policy";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_THAT(msg, HasSubstr("no policy from the learner at " + requests));
      EXPECT_THAT(msg, HasSubstr("no answer"));
      EXPECT_THAT(msg, HasSubstr(with_key ? "on the learner's --curve-authorized list"
                                          : "give --learner-curve-client-key"));
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
    EXPECT_FALSE(fs::exists(dir.path + "/refused.pb"));
  }

  // 3. The CLI: `bridge serve --learner ... --learner-curve-*` loads the
  //    newest snapshot and says which; with the stranger's key it exits 1.
  {
    Child serve({"bridge", "serve", "--learner", requests, "--learner-curve-client-key",
                 keys + "/bridge.secret", "--learner-curve-server-key", keys + "/learner.public",
                 "--policy", dir.path + "/cli.pb", "--listen", "tcp://127.0.0.1:*", "--dry-run",
                 "--testbed", testbed_path()},
                dir.path + "/serve.log");
    EXPECT_TRUE(eventually(
        [&] { return serve.log().find("bridge serve: policy") != std::string::npos; }, 20000ms))
        << serve.log();
    EXPECT_THAT(serve.log(), HasSubstr("policy_version " + std::to_string(newest)));
    serve.kill(SIGTERM);
    EXPECT_EQ(serve.wait(10000ms), 0) << serve.log();
  }
  const auto t0 = std::chrono::steady_clock::now();
  const CommandResult r = run_freefloat(
      "bridge serve --learner " + requests + " --learner-curve-client-key " + keys +
      "/stranger.secret --learner-curve-server-key " + keys + "/learner.public --policy " +
      dir.path + "/cli-refused.pb --learner-timeout-ms 300 --listen tcp://127.0.0.1:* --dry-run " +
      "--testbed " + testbed_path());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("freefloat: error: no policy from the learner at " + requests));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
  EXPECT_FALSE(fs::exists(dir.path + "/cli-refused.pb"));

  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60000ms), 0) << learner.log();
}

TEST(BridgeServeLearner, CurveClientFlagsComeInPairsAndKeysAreChecked) {
  const TempDir dir("bridge-learner-flags");
  const std::string keys = dir.path + "/keys";
  CommandResult r = run_freefloat("keygen --out " + keys + " --name bridge");
  if (r.status != 0) GTEST_SKIP() << "keygen unavailable: " << r.output;
  ASSERT_EQ(run_freefloat("keygen --out " + keys + " --name learner").status, 0);
  const std::string common =
      "bridge serve --learner tcp://127.0.0.1:9 --listen tcp://127.0.0.1:* "
      "--dry-run --learner-timeout-ms 50 --testbed " +
      testbed_path();
  r = run_freefloat(common + " --learner-curve-client-key " + keys + "/bridge.secret");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("needs both --learner-curve-client-key"));
  EXPECT_THAT(r.output, HasSubstr("got only --learner-curve-client-key"));
  r = run_freefloat(common + " --learner-curve-server-key " + keys + "/learner.public");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("got only --learner-curve-server-key"));
  // A secret others can read is refused, naming the file and the fix.
  const std::string open = keys + "/open.secret";
  fs::copy_file(keys + "/bridge.secret", open);
  ::chmod(open.c_str(), 0644);
  r = run_freefloat(common + " --learner-curve-client-key " + open +
                    " --learner-curve-server-key " + keys + "/learner.public");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr(open));
  EXPECT_THAT(r.output, HasSubstr("chmod 600"));
  // A public key file that holds no key.
  const std::string junk = keys + "/junk.public";
  std::ofstream(junk) << "not a key\n";
  r = run_freefloat(common + " --learner-curve-client-key " + keys +
                    "/bridge.secret --learner-curve-server-key " + junk);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr(junk));
  EXPECT_THAT(r.output, HasSubstr("not a public key file"));
  // A key file that does not exist (CLI11's own check names the option).
  r = run_freefloat(common + " --learner-curve-client-key " + keys +
                    "/missing.secret --learner-curve-server-key " + keys + "/learner.public");
  EXPECT_NE(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("missing.secret"));
  // Keys without a learner to use them with.
  r = run_freefloat("bridge serve --listen tcp://127.0.0.1:* --dry-run --policy " +
                    write_test_policy(dir.path + "/p.pb") + " --testbed " + testbed_path() +
                    " --learner-curve-client-key " + keys +
                    "/bridge.secret --learner-curve-server-key " + keys + "/learner.public");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("need --learner ENDPOINT"));
}

}  // namespace
}  // namespace freefloat::bridge
