// The compose fleet's topology without a Docker engine: the
// learner, three actors and the evaluator of deploy/docker-compose.yml run as
// local processes with the compose file's own command lines, through the
// image's entrypoint, with what docker provides done by hand: service names
// resolve to 127.0.0.1, container ports map to free host ports, the `runs`
// volume and the mounted config are directories of this host, and the actor
// ids come from FREEFLOAT_ACTOR_ID as under swarm. Checks what
// scripts/e2e-docker.sh checks: transitions from all three actors arrive
// (freefloat status and /metrics), a snapshot is written and evaluated, the
// learner carries on after an actor is killed, and everything stops cleanly.
#include "deploy_support.hpp"

#include "../support/metrics_client.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <optional>

namespace freefloat::deploy_test {
namespace {

// A TCP port nothing listens on now (bind to port 0 and read it back).
int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

bool port_free(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  close(fd);
  return ok;
}

// Three consecutive free ports (ingest, broadcast, requests).
int free_base_port() {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const int p = free_port();
    if (p < 65000 && port_free(p + 1) && port_free(p + 2)) return p;
  }
  throw std::runtime_error("no three consecutive free ports");
}

using freefloat::testing_support::http_get;
using freefloat::testing_support::logged_metrics_port;

using freefloat::testing_support::metric;

// Actors with transitions > 0 in /metrics (counter name with or without _total).
int actors_with_transitions(const std::string& text) {
  static const std::regex re(
      R"re(^freefloat_learner_actor_transitions(_total)?\{actor="([0-9]+)"\} ([0-9.e+]+)$)re");
  std::set<std::string> ids;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_match(line, m, re) && std::stod(m[3].str()) > 0) ids.insert(m[2].str());
  }
  return static_cast<int>(ids.size());
}

// Rows of `freefloat status`'s actor table with transitions > 0.
int actors_in_status(const std::string& table) {
  std::istringstream in(table);
  std::string line;
  bool rows = false;
  int n = 0;
  while (std::getline(in, line)) {
    if (line.rfind("actor  last seen", 0) == 0) {
      rows = true;
      continue;
    }
    if (!rows) continue;
    std::istringstream f(line);
    std::string id;
    double seen = 0, transitions = 0, lost = 0;
    if (f >> id >> seen >> transitions >> lost && transitions > 0) ++n;
  }
  return n;
}

bool any_file(const fs::path& dir, const std::string& prefix, const std::string& ext) {
  if (!fs::exists(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.rfind(prefix, 0) == 0 && e.path().extension() == ext) return true;
  }
  return false;
}

template <class F>
bool eventually(F&& f, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return f();
}

// `docker-compose -f docker-compose.yml [-f OVERRIDE]`: an override's
// command and healthcheck replace the base file's, as compose merges them.
Compose compose_with(const std::map<std::string, std::string>& vars,
                     const std::string& override_file) {
  Compose c = load_compose(vars);
  if (override_file.empty()) return c;
  const Compose o = load_compose(vars, deploy_dir() / override_file);
  for (const auto& [name, s] : o.services) {
    if (!s.command.empty()) c.services.at(name).command = s.command;
    if (!s.healthcheck.empty()) c.services.at(name).healthcheck = s.healthcheck;
  }
  return c;
}

void run_topology(const std::string& override_file) {
  TempDir tmp("ff-topology");
  const fs::path bin = binary_dir(tmp.path());
  const int base = free_base_port();
  const int metrics_port = free_port();
  // The e2e script's knobs (scripts/e2e-docker.sh), as shell variables.
  const Compose c = compose_with({{"TRAIN_CONFIG", "./config/smoke.yaml"},
                                  {"RUN_NAME", "topo"},
                                  {"ENVS_PER_ACTOR", "2"},
                                  {"ACTOR_BATCH", "128"},
                                  {"PUBLISH_EVERY", "50"}},
                                 override_file);
  // Compose secrets (/run/secrets/NAME), made as docs/deployment.md says.
  const fs::path keys = tmp.path() / "keys";
  Process kg({(bin / "freefloat").string(), "keygen", "--fleet", keys.string(), "--actors", "3"},
             {}, tmp.path() / "keygen.log");
  ASSERT_EQ(kg.wait_for(std::chrono::seconds(10)).exit_code, 0)
      << read_text(tmp.path() / "keygen.log");
  // The learner's config mount, resolved as compose does (relative to deploy/).
  std::string config_mount;
  for (const auto& v : c.services.at("learner").node["volumes"]) {
    const std::string s =
        interpolate(v.as<std::string>(), {{"TRAIN_CONFIG", "./config/smoke.yaml"}});
    if (s.find(":/config/train.yaml") != std::string::npos) config_mount = s.substr(0, s.find(':'));
  }
  ASSERT_EQ(config_mount, "./config/smoke.yaml");
  const fs::path config = fs::canonical(deploy_dir() / config_mount);
  const std::string b = "127.0.0.1:" + std::to_string(base);
  // "/keys" first: the later rules put paths under `keys` that it must not touch.
  const std::vector<std::pair<std::string, std::string>> repl{
      {"/keys", keys.string()},
      {"/run/secrets/learner_secret", (keys / "learner.secret").string()},
      {"/run/secrets/learner_public", (keys / "learner.public").string()},
      {"/run/secrets/actor_secret", (keys / "actor-1.secret").string()},
      {"/run/secrets/evaluator_secret", (keys / "evaluator.secret").string()},
      {"/run/secrets/curve_authorized", (keys / "authorized").string()},
      {"/config/train.yaml", config.string()},
      {"/runs/", (tmp.path() / "runs").string() + "/"},
      {"0.0.0.0:5555", b},
      {"learner:5555", b},
      {"127.0.0.1:5555", b},
      {"0.0.0.0:9100", "127.0.0.1:" + std::to_string(metrics_port)},
      {"0.0.0.0:9102", "127.0.0.1:0"},
      {"0.0.0.0:9103", "127.0.0.1:0"}};  // each actor's own metrics: any free port here
  const fs::path entry = source_dir() / "docker" / "entrypoint.sh";
  const auto start = [&](const std::string& service, std::map<std::string, std::string> env,
                         const std::string& log) {
    Argv argv{"sh", entry.string()};
    for (const auto& a : localize(c.services.at(service).command, repl)) argv.push_back(a);
    env["PATH"] = path_with(bin);
    return std::make_unique<Process>(argv, env, tmp.path() / log);
  };
  const fs::path run_dir = tmp.path() / "runs" / "topo";
  const auto log_of = [&](const char* f) { return read_text(tmp.path() / f); };

  // The keygen service first, as compose orders it: it keeps the pairs above
  // and adds the actor pairs its --actors asks for.
  auto keygen = start("keygen", {}, "keygen-service.log");
  ASSERT_EQ(keygen->wait_for(std::chrono::seconds(20)).exit_code, 0)
      << log_of("keygen-service.log");
  auto learner = start("learner", {}, "learner.log");
  // Before any actor: alive but not ready, saying what it waits for.
  std::string not_ready;
  EXPECT_TRUE(eventually([&] { return !(not_ready = http_get(metrics_port, "/readyz")).empty(); },
                         std::chrono::seconds(30)));
  EXPECT_NE(not_ready.find("503"), std::string::npos) << not_ready;
  EXPECT_NE(not_ready.find("no actor"), std::string::npos) << not_ready;
  auto evaluator = start("evaluator", {}, "evaluator.log");
  std::vector<std::unique_ptr<Process>> actors;
  for (int i = 1; i <= 3; ++i) {
    auto env = c.services.at("actor").environment;
    env["FREEFLOAT_ACTOR_ID"] = std::to_string(i);  // what swarm's {{.Task.Slot}} gives
    actors.push_back(start("actor", env, "actor-" + std::to_string(i) + ".log"));
  }
  const Argv status_cmd = localize(c.services.at("learner").healthcheck, repl);
  const auto status = [&] {
    Argv argv = status_cmd;
    argv[0] = (bin / "freefloat").string();
    Process p(argv, {}, tmp.path() / "status.log");
    return p.wait_for(std::chrono::seconds(15));
  };
  const auto metrics = [&] { return http_get(metrics_port, "/metrics"); };

  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(eventually([&] { return actors_with_transitions(metrics()) >= 3; },
                         std::chrono::seconds(180)))
      << metrics() << "\nlearner log:\n"
      << log_of("learner.log") << "\nactor-1 log:\n"
      << log_of("actor-1.log");
  EXPECT_TRUE(eventually(
      [&] {
        const auto r = status();
        return r.exit_code == 0 && actors_in_status(r.output) >= 3;
      },
      std::chrono::seconds(60)))
      << status().output;
  EXPECT_TRUE(eventually([&] { return any_file(run_dir / "snapshots", "policy-", ".pb"); },
                         std::chrono::seconds(240)))
      << log_of("learner.log");
  EXPECT_TRUE(eventually([&] { return any_file(run_dir / "eval", "policy-", ".json"); },
                         std::chrono::seconds(240)))
      << log_of("evaluator.log");
  // The evaluator and every actor serve their own metrics, ready once joined.
  std::string exported = metrics();
  {
    const int port = logged_metrics_port(log_of("evaluator.log"));
    ASSERT_GT(port, 0) << log_of("evaluator.log");
    EXPECT_NE(http_get(port, "/readyz").find("200 OK"), std::string::npos);
    const std::string text = http_get(port, "/metrics");
    EXPECT_NE(text.find("freefloat_evaluator_evaluations_total"), std::string::npos);
    exported += text;
  }
  for (int i = 1; i <= 3; ++i) {
    const std::string log = log_of(("actor-" + std::to_string(i) + ".log").c_str());
    const int port = logged_metrics_port(log);
    ASSERT_GT(port, 0) << log;
    const std::string ready = http_get(port, "/readyz");
    EXPECT_NE(ready.find("200 OK"), std::string::npos) << "actor-" << i << ": " << ready;
    const std::string text = http_get(port, "/metrics");
    EXPECT_NE(text.find("freefloat_actor_batches_sent_total"), std::string::npos);
    exported += text;
  }
  // What the alert rules and the dashboard query, the fleet exports (the
  // bridge's series come from `bridge serve`, not part of this fleet).
  const std::set<std::string> have = monitored_metrics(exported);
  for (const fs::path& file : {deploy_dir() / "prometheus" / "alerts.yml",
                               deploy_dir() / "grafana" / "freefloat-fleet.json"}) {
    for (const std::string& name : monitored_metrics(read_text(file))) {
      if (name.starts_with("freefloat_bridge_")) continue;
      EXPECT_TRUE(have.contains(name))
          << file.filename() << " names " << name << ", which no service of the fleet exports";
    }
  }
  // The healthcheck command passes against a running learner, and its
  // /healthz says ok; the log lines carry their UTC time.
  EXPECT_EQ(status().exit_code, 0);
  const std::string health = http_get(metrics_port, "/healthz");
  EXPECT_NE(health.find("200 OK"), std::string::npos) << health;
  EXPECT_NE(health.find("\r\n\r\nok\n"), std::string::npos) << health;
  // Ready: three actors send and learning has begun (a snapshot exists).
  const std::string ready = http_get(metrics_port, "/readyz");
  EXPECT_NE(ready.find("\r\n\r\nready\n"), std::string::npos) << ready;
  const std::string learner_log = log_of("learner.log");
  EXPECT_EQ(learner_log.find("[learner]"), 25u) << learner_log.substr(0, 200);  // after the stamp
  EXPECT_EQ(learner_log[4], '-');
  EXPECT_EQ(learner_log[23], 'Z');
  {
    // CURVE is on in both files: a client without keys gets no answer.
    Process p({(bin / "freefloat").string(), "status", "--learner", b}, {},
              tmp.path() / "plain-status.log");
    const ProcessResult r = p.wait_for(std::chrono::seconds(30));
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("freefloat: error:"), std::string::npos) << r.output;
  }
  std::cerr << "[topology] 3 actors, a snapshot and an evaluation after "
            << std::chrono::duration_cast<std::chrono::seconds>(std::chrono::steady_clock::now() -
                                                                t0)
                   .count()
            << " s\n";

  // Kill one actor as `docker kill` does; the learner carries on with two.
  const double steps_before = metric(metrics(), "freefloat_learner_env_steps").value_or(-1);
  ASSERT_GE(steps_before, 0) << metrics();
  actors[0]->kill(SIGKILL);
  actors[0]->wait_for(std::chrono::seconds(5));
  EXPECT_TRUE(eventually(
      [&] {
        return metric(metrics(), "freefloat_learner_env_steps").value_or(0) > steps_before + 500;
      },
      std::chrono::seconds(90)))
      << metrics();
  EXPECT_TRUE(learner->running()) << log_of("learner.log");

  // SIGTERM to everything; the learner writes summary.json. The learner goes
  // first: libzmq 4.3.4 can abort a process whose peer disconnects while
  // output to it is pending (docs/operations.md, "Known limitations"), and
  // actors stopping first on a loaded host did that to the learner here.
  learner->kill(SIGTERM);
  evaluator->kill(SIGTERM);
  for (auto& a : actors) a->kill(SIGTERM);
  const ProcessResult lr = learner->wait_for(std::chrono::seconds(60));
  EXPECT_FALSE(lr.timed_out) << lr.output;
  EXPECT_EQ(lr.exit_code, 0) << lr.output;
  EXPECT_TRUE(fs::exists(run_dir / "summary.json"));
  for (std::size_t i = 1; i < actors.size(); ++i) {
    const ProcessResult ar = actors[i]->wait_for(std::chrono::seconds(30));
    EXPECT_FALSE(ar.timed_out) << ar.output;
  }
  EXPECT_FALSE(evaluator->wait_for(std::chrono::seconds(60)).timed_out);
}

// Keys from the keygen service's volume; every socket encrypted, the
// healthcheck a CURVE client too.
TEST(ComposeTopology, LearnerThreeActorsAndEvaluatorRunAsTheComposeFileSays) { run_topology(""); }

// The same fleet with the secrets override: keys from files of this host.
TEST(ComposeTopology, TheSameFleetRunsWithTheCurveOverride) {
  run_topology("docker-compose.curve.yml");
}

}  // namespace
}  // namespace freefloat::deploy_test
