// `freefloat actor --metrics`: the actor's Prometheus series, /healthz and
// /readyz, served while it runs against a real learner.
#include "cluster_support.hpp"

#include <gmock/gmock.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <regex>

namespace {

// One GET on 127.0.0.1:port; "" when nothing answers.
std::string http_get(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string body;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string req = "GET " + path + " HTTP/1.1\r\nHost: x\r\n\r\n";
    if (::send(fd, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size())) {
      char buf[4096];
      for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) body.append(buf, std::size_t(n));
    }
  }
  ::close(fd);
  return body;
}

double series(const std::string& exposition, const std::string& name) {
  const std::regex line("\n" + name + " ([0-9.e+]+)");
  std::smatch m;
  return std::regex_search(exposition, m, line) ? std::stod(m[1]) : -1.0;
}

TEST(ActorService, MetricsHealthAndReadinessAreServedWhileItRuns) {
  TempDir dir("actor-metrics");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  std::vector<std::string> args = actor_args(ep, 0);
  args.insert(args.end(), {"--metrics", "127.0.0.1:0"});
  Process actor(args, dir.path() / "actor.log");
  int port = 0;
  const std::regex url("metrics http://127\\.0\\.0\\.1:([0-9]+)");
  for (int i = 0; i < 400 && port == 0; ++i) {
    std::smatch m;
    const std::string log = read_text(dir.path() / "actor.log");
    if (std::regex_search(log, m, url)) port = std::stoi(m[1]);
    std::this_thread::sleep_for(25ms);
  }
  ASSERT_GT(port, 0) << read_text(dir.path() / "actor.log");
  // Joined and stepping: ready, healthy, counters rising.
  std::string metrics;
  for (int i = 0; i < 400; ++i) {
    metrics = http_get(port, "/metrics");
    if (series(metrics, "freefloat_actor_batches_sent_total") > 2) break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_GT(series(metrics, "freefloat_actor_env_steps_total"), 0.0) << metrics;
  EXPECT_GT(series(metrics, "freefloat_actor_batches_sent_total"), 2.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_actor_weights_version"), 0.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_actor_batches_dropped_total"), 0.0) << metrics;
  EXPECT_THAT(http_get(port, "/readyz"), ::testing::HasSubstr("200"));
  EXPECT_THAT(http_get(port, "/healthz"), ::testing::HasSubstr("200"));
  const double steps = series(metrics, "freefloat_actor_env_steps_total");
  std::this_thread::sleep_for(500ms);
  EXPECT_GT(series(http_get(port, "/metrics"), "freefloat_actor_env_steps_total"), steps);

  // Before it has joined (no learner there): alive but not ready.
  std::vector<std::string> lonely = actor_args(ep, 1);
  lonely[6] = "tcp://127.0.0.1:1";  // --requests: nobody answers
  lonely.insert(lonely.end(), {"--metrics", "127.0.0.1:0"});
  Process waiting(lonely, dir.path() / "lonely.log");
  int lonely_port = 0;
  for (int i = 0; i < 400 && lonely_port == 0; ++i) {
    std::smatch m;
    const std::string log = read_text(dir.path() / "lonely.log");
    if (std::regex_search(log, m, url)) lonely_port = std::stoi(m[1]);
    std::this_thread::sleep_for(25ms);
  }
  ASSERT_GT(lonely_port, 0) << read_text(dir.path() / "lonely.log");
  const std::string not_ready = http_get(lonely_port, "/readyz");
  EXPECT_THAT(not_ready, ::testing::HasSubstr("503"));
  EXPECT_THAT(not_ready, ::testing::HasSubstr("not joined to the learner yet"));
  EXPECT_THAT(http_get(lonely_port, "/healthz"), ::testing::HasSubstr("200"));

  // A bad --metrics is refused by name.
  std::vector<std::string> bad = actor_args(ep, 2);
  bad.insert(bad.end(), {"--metrics", "127.0.0.1:notaport"});
  Process refused(bad, dir.path() / "bad.log");
  EXPECT_NE(refused.wait(10s), 0);
  EXPECT_THAT(read_text(dir.path() / "bad.log"),
              ::testing::HasSubstr("--metrics '127.0.0.1:notaport'"));
}

}  // namespace
