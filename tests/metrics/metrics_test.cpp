#include "freefloat/metrics/metrics.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

namespace freefloat::metrics {
namespace {

struct HttpResponse {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
};

// A real HTTP client over a socket: sends `request` verbatim, reads to EOF.
HttpResponse http(std::uint16_t port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const timeval patience{10, 0};  // a server that never answers fails the test, not hangs it
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &patience, sizeof patience);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  std::size_t off = 0;
  while (off < request.size()) {
    const ssize_t n = ::send(fd, request.data() + off, request.size() - off, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close early (431)
    off += static_cast<std::size_t>(n);
  }
  std::string raw;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) raw.append(buf, n);
  ::close(fd);
  HttpResponse r;
  const std::size_t end = raw.find("\r\n\r\n");
  if (end == std::string::npos) return r;
  std::istringstream head(raw.substr(0, end));
  std::string line;
  std::getline(head, line);
  if (line.rfind("HTTP/1.1 ", 0) == 0) r.status = std::stoi(line.substr(9, 3));
  while (std::getline(head, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t colon = line.find(": ");
    if (colon != std::string::npos) r.headers[line.substr(0, colon)] = line.substr(colon + 2);
  }
  r.body = raw.substr(end + 4);
  return r;
}

// Parses the exposition format into sample key -> value, checking that every
// sample is preceded by HELP and TYPE lines of its family.
std::map<std::string, double> parse_exposition(const std::string& text,
                                               std::map<std::string, std::string>* types) {
  std::map<std::string, double> samples;
  std::istringstream in(text);
  std::string line, family;
  bool help = false;
  while (std::getline(in, line)) {
    if (line.rfind("# HELP ", 0) == 0) {
      family = line.substr(7, line.find(' ', 7) - 7);
      help = true;
    } else if (line.rfind("# TYPE ", 0) == 0) {
      EXPECT_TRUE(help) << line;
      const std::string name = line.substr(7, line.find(' ', 7) - 7);
      EXPECT_EQ(name, family);
      (*types)[name] = line.substr(line.rfind(' ') + 1);
    } else if (!line.empty()) {
      const std::size_t sp = line.rfind(' ');
      const std::string key = line.substr(0, sp);
      EXPECT_EQ(key.rfind(family, 0), 0u) << "sample " << key << " outside family " << family;
      const std::string v = line.substr(sp + 1);
      samples[key] = v == "NaN" ? std::nan("") : v == "+Inf" ? INFINITY : std::stod(v);
    }
  }
  return samples;
}

TEST(MetricsRegistry, EnforcesPrometheusNaming) {
  MetricsRegistry m;
  EXPECT_THROW(m.counter("freefloat_updates", "no _total"), std::invalid_argument);
  EXPECT_THROW(m.gauge("freefloat_size_total", "gauge with _total"), std::invalid_argument);
  EXPECT_THROW(m.gauge("9lives", "starts with a digit"), std::invalid_argument);
  EXPECT_THROW(m.gauge("has-dash", "dash"), std::invalid_argument);
  EXPECT_THROW(m.gauge("ok", "bad label", {{"__reserved", "x"}}), std::invalid_argument);
  EXPECT_THROW(m.gauge("ok", "bad label", {{"a-b", "x"}}), std::invalid_argument);
  Counter& a = m.counter("freefloat_a_total", "A.");
  EXPECT_EQ(&a, &m.counter("freefloat_a_total", "A."));  // same metric again
  EXPECT_THROW(m.counter("freefloat_a_total", "other help"), std::invalid_argument);
  m.counter("freefloat_r_total", "R.", {{"reason", "nan"}});
  EXPECT_THROW(m.counter("freefloat_r_total", "R.", {{"actor", "1"}}), std::invalid_argument);
  EXPECT_THROW(a.inc(-1), std::invalid_argument);
}

TEST(MetricsRegistry, RendersTheTextExpositionFormat) {
  MetricsRegistry m;
  m.counter("freefloat_learner_updates_total", "Learner updates applied.").inc(3);
  Counter& nan = m.counter("freefloat_learner_transitions_rejected_total",
                           "Transitions refused at ingest, by reason.", {{"reason", "non_finite"}});
  m.counter("freefloat_learner_transitions_rejected_total",
            "Transitions refused at ingest, by reason.", {{"reason", "malformed"}})
      .inc();
  nan.inc(256);
  m.gauge("freefloat_learner_loss", "Critic loss.\nLast update.").set(0.125);
  m.gauge("freefloat_odd_labels", "Escapes.", {{"path", "a\"b\\c\nd"}}).set(-2.5);
  m.gauge("freefloat_inf", "Inf.").set(std::numeric_limits<double>::infinity());
  EXPECT_EQ(m.render_prometheus(),
            "# HELP freefloat_inf Inf.\n"
            "# TYPE freefloat_inf gauge\n"
            "freefloat_inf +Inf\n"
            "# HELP freefloat_learner_loss Critic loss.\\nLast update.\n"
            "# TYPE freefloat_learner_loss gauge\n"
            "freefloat_learner_loss 0.125\n"
            "# HELP freefloat_learner_transitions_rejected_total Transitions refused at ingest, "
            "by reason.\n"
            "# TYPE freefloat_learner_transitions_rejected_total counter\n"
            "freefloat_learner_transitions_rejected_total{reason=\"malformed\"} 1\n"
            "freefloat_learner_transitions_rejected_total{reason=\"non_finite\"} 256\n"
            "# HELP freefloat_learner_updates_total Learner updates applied.\n"
            "# TYPE freefloat_learner_updates_total counter\n"
            "freefloat_learner_updates_total 3\n"
            "# HELP freefloat_odd_labels Escapes.\n"
            "# TYPE freefloat_odd_labels gauge\n"
            "freefloat_odd_labels{path=\"a\\\"b\\\\c\\nd\"} -2.5\n");
}

TEST(MetricsRegistry, RemoveDropsOneSeriesAndARecreatedOneStartsAtZero) {
  MetricsRegistry m;
  const Labels a{{"actor", "1"}}, b{{"actor", "2"}};
  m.counter("freefloat_x_total", "X.", a).inc(5);
  m.counter("freefloat_x_total", "X.", b).inc(7);
  EXPECT_TRUE(m.remove("freefloat_x_total", a));
  EXPECT_FALSE(m.remove("freefloat_x_total", a));
  EXPECT_FALSE(m.remove("freefloat_none_total", a));
  const std::string text = m.render_prometheus();
  EXPECT_EQ(text.find("actor=\"1\""), std::string::npos) << text;
  EXPECT_NE(text.find("freefloat_x_total{actor=\"2\"} 7"), std::string::npos) << text;
  EXPECT_EQ(m.counter("freefloat_x_total", "X.", a).value(), 0.0);
}

TEST(MetricsHttpServer, ServesMetricsToARealHttpClient) {
  MetricsRegistry m;
  Counter& updates = m.counter("freefloat_learner_updates_total", "Updates.");
  Gauge& seen = m.gauge("freefloat_learner_actor_last_seen_seconds", "Last batch, unix time.",
                        {{"actor", "3"}});
  updates.inc(41);
  seen.set(1700000000.5);
  MetricsHttpServer server(m);
  ASSERT_GT(server.port(), 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/metrics");
  updates.inc();
  HttpResponse r =
      http(server.port(), "GET /metrics HTTP/1.1\r\nHost: x\r\nAccept: text/plain\r\n\r\n");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.headers["Content-Type"], "text/plain; version=0.0.4; charset=utf-8");
  EXPECT_EQ(r.headers["Content-Length"], std::to_string(r.body.size()));
  std::map<std::string, std::string> types;
  auto samples = parse_exposition(r.body, &types);
  EXPECT_EQ(samples["freefloat_learner_updates_total"], 42);
  EXPECT_EQ(samples["freefloat_learner_actor_last_seen_seconds{actor=\"3\"}"], 1700000000.5);
  EXPECT_EQ(types["freefloat_learner_updates_total"], "counter");
  EXPECT_EQ(types["freefloat_learner_actor_last_seen_seconds"], "gauge");

  EXPECT_EQ(http(server.port(), "GET /metrics?x=1 HTTP/1.0\r\n\r\n").status, 200);
  HttpResponse head = http(server.port(), "HEAD /metrics HTTP/1.1\r\n\r\n");
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.body.empty());
  EXPECT_EQ(http(server.port(), "GET / HTTP/1.1\r\n\r\n").status, 404);
  EXPECT_EQ(http(server.port(), "GET /metricsx HTTP/1.1\r\n\r\n").status, 404);
  EXPECT_EQ(http(server.port(), "POST /metrics HTTP/1.1\r\n\r\n").status, 405);
  EXPECT_EQ(http(server.port(), "garbage\r\n\r\n").status, 400);
  EXPECT_EQ(http(server.port(), "GET /metrics HTTP/1.1\r\nX: " + std::string(20000, 'a')).status,
            431);
  // Still serving after all that.
  EXPECT_EQ(http(server.port(), "GET /metrics HTTP/1.1\r\n\r\n").status, 200);
}

TEST(MetricsHttpServer, HealthzSaysOkOrTheReasonItIsNot) {
  MetricsRegistry m;
  std::atomic<bool> stalled{false};
  MetricsServerOptions o;
  o.unhealthy = [&] { return stalled.load() ? std::string("no update for 120 s") : std::string(); };
  MetricsHttpServer server(m, o);
  HttpResponse r = http(server.port(), "GET /healthz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "ok\n");
  stalled = true;
  r = http(server.port(), "GET /healthz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body, "no update for 120 s\n");
  MetricsHttpServer plain(m);  // no check: serving is healthy (and ready)
  EXPECT_EQ(http(plain.port(), "GET /healthz HTTP/1.1\r\n\r\n").status, 200);
  EXPECT_EQ(http(plain.port(), "GET /readyz HTTP/1.1\r\n\r\n").body, "ready\n");
}

TEST(MetricsHttpServer, ReadyzSaysWhatItWaitsFor) {
  MetricsRegistry m;
  std::atomic<bool> waiting{true};
  MetricsServerOptions o;
  o.not_ready = [&] { return waiting.load() ? std::string("no actor") : std::string(); };
  MetricsHttpServer server(m, o);
  HttpResponse r = http(server.port(), "GET /readyz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body, "no actor\n");
  EXPECT_EQ(http(server.port(), "GET /healthz HTTP/1.1\r\n\r\n").status, 200);  // alive all along
  waiting = false;
  r = http(server.port(), "GET /readyz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "ready\n");
}

TEST(MetricsHttpServer, CurlCanScrapeItWhenInstalled) {
  if (std::system("command -v curl > /dev/null 2>&1") != 0) GTEST_SKIP() << "no curl";
  MetricsRegistry m;
  m.counter("freefloat_env_steps_total", "Env steps.").inc(7);
  MetricsHttpServer server(m);
  const std::string out =
      (std::filesystem::temp_directory_path() / ("ff-curl-" + std::to_string(::getpid()))).string();
  ASSERT_EQ(std::system(("curl -sf " + server.url() + " -o " + out).c_str()), 0);
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("freefloat_env_steps_total 7\n"), std::string::npos) << ss.str();
  std::filesystem::remove(out);
}

TEST(MetricsHttpServer, RefusesNonLoopbackUnlessAllowed) {
  MetricsRegistry m;
  MetricsServerOptions o;
  o.host = "0.0.0.0";
  EXPECT_THROW(MetricsHttpServer(m, o), std::invalid_argument);
  o.host = "not-an-ip";
  o.allow_remote = true;
  EXPECT_THROW(MetricsHttpServer(m, o), std::invalid_argument);
}

// Slow-loris clients: some connect and send nothing, one asks for a large
// exposition and never reads it. Each is dropped after read_timeout, so a
// scraper behind them is answered within that many timeouts, not never.
TEST(MetricsHttpServer, ClientsThatStallOrDoNotReadAreDroppedAfterTheTimeout) {
  MetricsRegistry m;
  // ~9 MB of text: more than the server's send buffer (up to 4 MB,
  // tcp_wmem) and the stalled reader's small window hold together.
  for (int i = 0; i < 250000; ++i)
    m.gauge("freefloat_many", "Many series.", {{"i", std::to_string(i)}}).set(i);
  MetricsServerOptions o;
  o.read_timeout = std::chrono::milliseconds(300);
  MetricsHttpServer server(m, o);
  const auto connect_to = [&](int receive_buffer) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0)  // before connect: it sets the window the server sees
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(server.port());
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    return fd;
  };
  const int reader_that_never_reads = connect_to(4096);
  const std::string get = "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_EQ(::send(reader_that_never_reads, get.data(), get.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(get.size()));
  std::vector<int> silent;
  for (int i = 0; i < 3; ++i) silent.push_back(connect_to(0));
  const auto t0 = std::chrono::steady_clock::now();
  const HttpResponse r = http(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "ok\n");
  // Four stalled connections of 0.3 s each, plus the lingering closes.
  EXPECT_LT(waited, 4 * 0.3 + 2.0) << "the server was held by a stalled client";
  for (int fd : silent) ::close(fd);
  ::close(reader_that_never_reads);
}

TEST(MetricsHttpServer, ScrapesWhileOtherThreadsCount) {
  MetricsRegistry m;
  Counter& c = m.counter("freefloat_transitions_total", "T.");
  MetricsHttpServer server(m);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    while (!stop) c.inc();
  });
  double last = -1;
  for (int i = 0; i < 20; ++i) {
    HttpResponse r = http(server.port(), "GET /metrics HTTP/1.1\r\n\r\n");
    ASSERT_EQ(r.status, 200);
    std::map<std::string, std::string> types;
    const double v = parse_exposition(r.body, &types)["freefloat_transitions_total"];
    EXPECT_GE(v, last);  // monotonic across scrapes
    last = v;
  }
  stop = true;
  writer.join();
  EXPECT_EQ(server.requests(), 20u);
}

TEST(MetricsJsonlWriter, AppendsOneObjectPerInterval) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("ff-metrics-" + std::to_string(::getpid()) + ".jsonl"))
                               .string();
  std::filesystem::remove(path);
  MetricsRegistry m;
  Counter& steps = m.counter("freefloat_env_steps_total", "Env steps.");
  m.counter("freefloat_learner_transitions_rejected_total", "R.", {{"reason", "shape"}}).inc(2);
  {
    MetricsJsonlWriter w(path, m, std::chrono::hours(1));
    steps.inc(10);
    EXPECT_TRUE(w.maybe_write());   // first line at once
    EXPECT_FALSE(w.maybe_write());  // not yet due
    steps.inc(5);
    w.write();
  }
  {
    MetricsJsonlWriter again(path, m);  // appends, never truncates
    again.write();
  }
  std::ifstream f(path);
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(f, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["freefloat_env_steps_total"], 10);
  EXPECT_EQ(lines[1]["freefloat_env_steps_total"], 15);
  EXPECT_EQ(lines[1]["freefloat_learner_transitions_rejected_total{reason=\"shape\"}"], 2);
  EXPECT_GT(lines[2]["time_unix_ms"].get<std::int64_t>(), 1600000000000);
  EXPECT_TRUE(lines[2].contains("elapsed_seconds"));
  std::filesystem::remove(path);
  EXPECT_THROW(MetricsJsonlWriter("/nonexistent-dir/x.jsonl", m), std::runtime_error);
}

// A full disk loses lines, counted, and never throws: metrics must not stop
// the learner they measure. /dev/full fails every write with ENOSPC.
TEST(MetricsJsonlWriter, AFullDiskLosesLinesWithoutThrowing) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  MetricsRegistry m;
  m.counter("freefloat_env_steps_total", "Env steps.").inc(3);
  MetricsJsonlWriter w("/dev/full", m, std::chrono::milliseconds(0));
  // The stream buffers: a line of a few hundred bytes fails at its flush.
  EXPECT_FALSE(w.write());
  EXPECT_FALSE(w.maybe_write());
  EXPECT_EQ(w.lines_lost(), 2u);
  EXPECT_NE(w.last_error().find("/dev/full"), std::string::npos) << w.last_error();
  EXPECT_NE(w.last_error().find("disk full?"), std::string::npos) << w.last_error();
}

}  // namespace
}  // namespace freefloat::metrics
