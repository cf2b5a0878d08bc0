// Deployment files (docs/deployment.md) checked without a Docker
// engine: docker-compose validates the compose file; the k8s manifests parse
// and run the same image, ports and command lines as the compose services;
// every `freefloat ...` command line of both is accepted by the real binary's
// parser, so a renamed or removed flag fails here rather than in a cluster.
#include "deploy_support.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <set>

namespace freefloat::deploy_test {
namespace {

bool on_path(const std::string& tool) {
  const char* p = std::getenv("PATH");
  std::istringstream dirs(p != nullptr ? p : "");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    if (!d.empty() && access((fs::path(d) / tool).c_str(), X_OK) == 0) return true;
  }
  return false;
}

// docker-compose (v1) or the `docker compose` plugin; config needs no engine.
ProcessResult compose_config(const TempDir& tmp, const Argv& extra) {
  Argv argv{"docker-compose"};
  for (const auto& a : extra) argv.push_back(a);
  // An unreachable DOCKER_HOST proves the check needs no engine.
  Process p(argv, {{"DOCKER_HOST", "unix://" + (tmp.path() / "no-engine.sock").string()}},
            tmp.path() / "compose.log");
  return p.wait_for(std::chrono::seconds(60));
}

TEST(Compose, DockerComposeConfigValidatesTheFileWithEveryProfile) {
  if (!on_path("docker-compose"))
    GTEST_SKIP() << "docker-compose not installed (Debian package docker-compose); the compose "
                    "file is not validated";
  TempDir tmp("ff-compose");
  const std::string file = (deploy_dir() / "docker-compose.yml").string();
  const std::string env = (deploy_dir() / ".env.example").string();
  for (const Argv& profiles : {Argv{}, Argv{"--profile", "hil", "--profile", "monitoring"}}) {
    Argv args{"-f", file, "--env-file", env};
    args.insert(args.end(), profiles.begin(), profiles.end());
    args.push_back("config");
    const ProcessResult r = compose_config(tmp, args);
    ASSERT_FALSE(r.timed_out);
    EXPECT_EQ(r.exit_code, 0) << "docker-compose " << join(args) << ":\n" << r.output;
    // The resolved file names every service of the selected profiles.
    for (const char* s : {"learner:", "actor:", "evaluator:"})
      EXPECT_NE(r.output.find(s), std::string::npos) << s;
    if (!profiles.empty()) {
      for (const char* s : {"bridge:", "robot-sim-a:", "robot-sim-b:", "prometheus:"})
        EXPECT_NE(r.output.find(s), std::string::npos) << s;
    }
  }
  // The CURVE override on top (its secrets' files need not exist for config).
  const ProcessResult curve =
      compose_config(tmp, {"-f", file, "-f", (deploy_dir() / "docker-compose.curve.yml").string(),
                           "--env-file", env, "config", "-q"});
  EXPECT_EQ(curve.exit_code, 0) << curve.output;
  // docker-compose rejects what the schema does not allow: the check can fail.
  std::ofstream(tmp.path() / "bad.yml")
      << "version: \"3.9\"\nservices:\n  a:\n    image: x\n    replicas_typo: 2\n";
  const ProcessResult bad =
      compose_config(tmp, {"-f", (tmp.path() / "bad.yml").string(), "config", "-q"});
  EXPECT_NE(bad.exit_code, 0) << bad.output;
}

// The monitoring profile's Prometheus config loads, and every alert rule
// fires on the series its unit test gives it and not on the healthy ones.
TEST(Monitoring, PromtoolAcceptsTheConfigAndTheAlertRulesPassTheirUnitTests) {
  if (!on_path("promtool"))
    GTEST_SKIP() << "promtool not installed (Debian package prometheus, which "
                    "scripts/install-deps.sh installs); the alert rules are not checked";
  TempDir tmp("ff-promtool");
  const fs::path dir = deploy_dir() / "prometheus";
  for (const Argv& args : {Argv{"promtool", "check", "config", (dir / "prometheus.yml").string()},
                           Argv{"promtool", "test", "rules", (dir / "alerts_test.yml").string()}}) {
    Process p(args, {}, tmp.path() / "promtool.log");
    const ProcessResult r = p.wait_for(std::chrono::seconds(120));
    ASSERT_FALSE(r.timed_out);
    EXPECT_EQ(r.exit_code, 0) << join(args) << ":\n" << r.output;
  }
  // The check can fail: a rule file with a broken expression is refused.
  std::ofstream(tmp.path() / "bad.yml")
      << "groups:\n  - name: g\n    rules:\n      - alert: A\n        expr: rate(x[5m]\n";
  Process bad({"promtool", "check", "rules", (tmp.path() / "bad.yml").string()}, {},
              tmp.path() / "bad.log");
  EXPECT_NE(bad.wait_for(std::chrono::seconds(60)).exit_code, 0);
}

// Every panel of the Grafana dashboard queries Prometheus through the
// import-time datasource, and the alert rules and the dashboard name only
// metrics of the fleet (compose_topology_test.cpp checks that the running
// services export each of them).
TEST(Monitoring, TheDashboardIsImportableAndNamesOnlyFreefloatMetrics) {
  const auto dashboard =
      nlohmann::json::parse(read_text(deploy_dir() / "grafana" / "freefloat-fleet.json"));
  EXPECT_EQ(dashboard.at("__inputs").at(0).at("name"), "DS_PROMETHEUS");
  ASSERT_GE(dashboard.at("panels").size(), 10u);
  std::set<std::string> titles;
  for (const auto& panel : dashboard.at("panels")) {
    EXPECT_TRUE(titles.insert(panel.at("title").get<std::string>()).second) << panel.at("title");
    EXPECT_EQ(panel.at("datasource").at("uid"), "${DS_PROMETHEUS}");
    ASSERT_FALSE(panel.at("targets").empty()) << panel.at("title");
    for (const auto& t : panel.at("targets"))
      EXPECT_FALSE(monitored_metrics(t.at("expr").get<std::string>()).empty()) << t.at("expr");
  }
  EXPECT_GE(monitored_metrics(read_text(deploy_dir() / "prometheus" / "alerts.yml")).size(), 10u);
}

TEST(Swarm, StackDeployRendersTheComposeFileWithoutWhatSwarmRefuses) {
  if (!on_path("docker-compose"))
    GTEST_SKIP() << "docker-compose not installed: deploy/stack-deploy.sh cannot render";
  TempDir tmp("ff-stack");
  for (const bool monitoring : {false, true}) {
    Argv argv{"bash", (deploy_dir() / "stack-deploy.sh").string(), "--print"};
    if (monitoring) argv.insert(argv.end(), {"--profile", "monitoring"});
    Process p(argv, {{"DOCKER_HOST", "unix://" + (tmp.path() / "none.sock").string()}},
              tmp.path() / "stack.log");
    const ProcessResult r = p.wait_for(std::chrono::seconds(60));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const YAML::Node doc = YAML::Load(r.output.substr(r.output.find("services:")));
    std::set<std::string> names;
    for (const auto& kv : doc["services"]) {
      names.insert(kv.first.as<std::string>());
      EXPECT_FALSE(kv.second["profiles"]) << kv.first.as<std::string>();
      EXPECT_FALSE(kv.second["build"]) << kv.first.as<std::string>();
    }
    std::set<std::string> want{"keygen", "learner", "actor", "evaluator"};
    if (monitoring) want.insert("prometheus");
    EXPECT_EQ(names, want);
    const YAML::Node learner = doc["services"]["learner"];
    EXPECT_EQ(learner["deploy"]["endpoint_mode"].as<std::string>(), "dnsrr");
    std::set<int> published;
    for (const auto& port : learner["ports"]) {
      EXPECT_EQ(port["mode"].as<std::string>(), "host");
      published.insert(port["target"].as<int>());
    }
    EXPECT_EQ(published, (std::set<int>{5555, 5556, 5557, 9100}));
    EXPECT_EQ(doc["services"]["actor"]["environment"]["FREEFLOAT_ACTOR_ID"].as<std::string>(),
              "{{.Task.Slot}}");
  }
}

TEST(Swarm, StackDeployWithCurveSecretsHandsEveryServiceItsKeysAsSecrets) {
  if (!on_path("docker-compose"))
    GTEST_SKIP() << "docker-compose not installed: deploy/stack-deploy.sh cannot render";
  TempDir tmp("ff-stack-secrets");
  const std::string keys = (tmp.path() / "keys").string();
  Process keygen({FREEFLOAT_BINARY, "keygen", "--fleet", keys, "--actors", "2"}, {},
                 tmp.path() / "keygen.log");
  ASSERT_EQ(keygen.wait_for(std::chrono::seconds(60)).exit_code, 0);
  Process p({"bash", (deploy_dir() / "stack-deploy.sh").string(), "--curve-secrets", "--print"},
            {{"DOCKER_HOST", "unix://" + (tmp.path() / "none.sock").string()}, {"KEYS_DIR", keys}},
            tmp.path() / "stack.log");
  const ProcessResult r = p.wait_for(std::chrono::seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The rendered file starts at its first top-level key (any warnings come first).
  std::size_t start = r.output.find("services:");
  for (const char* key : {"networks:", "secrets:"}) start = std::min(start, r.output.find(key));
  const YAML::Node doc = YAML::Load(r.output.substr(start));
  // No keygen and no node-local key volume: on several nodes it reaches one.
  EXPECT_FALSE(doc["services"]["keygen"]);
  EXPECT_FALSE(doc["volumes"] && doc["volumes"]["keys"]);
  std::set<std::string> read;
  for (const char* name : {"learner", "actor", "evaluator"}) {
    const YAML::Node service = doc["services"][name];
    ASSERT_TRUE(service) << name;
    for (const auto& v : service["volumes"])
      EXPECT_EQ(v.as<std::string>().find(":/keys"), std::string::npos) << name;
    ASSERT_TRUE(service["secrets"]) << name;
    for (const auto& secret : service["secrets"]) read.insert(secret["source"].as<std::string>());
    for (const auto& arg : service["command"])
      EXPECT_EQ(arg.as<std::string>().rfind("/keys/", 0), std::string::npos) << name << ": " << arg;
  }
  // Exactly the secrets a deployed service reads, each from a key file that exists.
  std::set<std::string> listed;
  for (const auto& kv : doc["secrets"]) {
    listed.insert(kv.first.as<std::string>());
    const std::string file = kv.second["file"].as<std::string>();
    EXPECT_EQ(file.rfind(keys, 0), 0u) << file;
    EXPECT_TRUE(std::filesystem::exists(file)) << file;
  }
  EXPECT_EQ(listed, read);
  EXPECT_EQ(read.count("learner_secret"), 1u);
  EXPECT_EQ(read.count("actor_secret"), 1u);
}

TEST(Compose, EnvExampleHoldsEveryKnobWithTheComposeDefault) {
  const auto env = read_env_file(deploy_dir() / ".env.example");
  auto vars = interpolations(read_text(deploy_dir() / "docker-compose.yml"));
  for (const auto& v : interpolations(read_text(deploy_dir() / "docker-compose.curve.yml")))
    vars.push_back(v);
  ASSERT_FALSE(vars.empty());
  for (const auto& v : vars) {
    ASSERT_TRUE(v.has_fallback) << "${" << v.name << "} needs a default (${" << v.name << ":-...})";
    ASSERT_EQ(env.count(v.name), 1u) << v.name << " is missing from deploy/.env.example";
    EXPECT_EQ(env.at(v.name), v.fallback)
        << v.name << ": .env.example and the compose default differ";
  }
}

TEST(Compose, ServicesHaveTheDocumentedShape) {
  const Compose c = load_compose();
  for (const char* s : {"keygen", "learner", "actor", "evaluator", "bridge", "robot-sim-a",
                        "robot-sim-b", "prometheus"})
    ASSERT_EQ(c.services.count(s), 1u) << s;
  const auto& learner = c.services.at("learner");
  EXPECT_FALSE(learner.healthcheck.empty());
  // A crash (e.g. zeromq/libzmq#4841) restarts and resumes; a finished run does not.
  EXPECT_EQ(learner.node["restart"].as<std::string>(), "on-failure:3");
  std::set<int> ports(learner.container_ports.begin(), learner.container_ports.end());
  EXPECT_EQ(ports, (std::set<int>{5555, 5556, 5557, 9100}));
  // Actors scale by replicas and must not pin an id (the entrypoint assigns one).
  const auto& actor = c.services.at("actor");
  EXPECT_EQ(actor.node["deploy"]["replicas"].as<std::string>(), "${ACTORS:-3}");
  EXPECT_EQ(std::count(actor.command.begin(), actor.command.end(), "--id"), 0);
  EXPECT_EQ(actor.command.at(3), "learner:5555");
  for (const char* s : {"bridge", "robot-sim-a", "robot-sim-b"})
    EXPECT_EQ(c.services.at(s).profiles, Argv{"hil"}) << s;
  EXPECT_EQ(c.services.at("prometheus").profiles, Argv{"monitoring"});
  // The learner alone holds the run directory; the evaluator is its client.
  const auto mounts = [&](const char* s) {
    std::set<std::string> m;
    for (const auto& v : c.services.at(s).node["volumes"]) m.insert(v.as<std::string>());
    return m;
  };
  EXPECT_EQ(mounts("learner").count("runs:/runs"), 1u);
  EXPECT_EQ(mounts("evaluator"), std::set<std::string>{"keys:/keys:ro"});
  EXPECT_EQ(c.services.at("evaluator").command,
            (Argv{"freefloat", "evaluator", "--learner", "learner:5555", "--metrics",
                  "0.0.0.0:9103", "--allow-remote-metrics", "--curve-client-key",
                  "/keys/evaluator.secret", "--curve-server-key", "/keys/learner.public"}));
  // The scrape config targets the learner's metrics port by service name.
  const YAML::Node prom = YAML::LoadFile((deploy_dir() / "prometheus" / "prometheus.yml").string());
  EXPECT_EQ(prom["scrape_configs"][0]["static_configs"][0]["targets"][0].as<std::string>(),
            "learner:9100");
}

TEST(K8s, ManifestsRunTheComposeImageCommandsAndPorts) {
  const Compose c = load_compose();
  const auto docs = load_k8s_documents();
  const auto containers = k8s_containers(docs);
  std::map<std::string, K8sContainer> by_name;
  for (const auto& k : containers) by_name[k.name] = k;
  ASSERT_EQ(by_name.count("learner"), 1u);
  ASSERT_EQ(by_name.count("actor"), 1u);
  ASSERT_EQ(by_name.count("evaluator"), 1u);
  EXPECT_EQ(by_name.at("learner").workload_kind, "StatefulSet");
  EXPECT_EQ(by_name.at("actor").workload_kind, "Deployment");
  EXPECT_EQ(by_name.at("evaluator").workload_kind, "Deployment");
  EXPECT_EQ(by_name.at("actor").replicas,
            std::stoi(read_env_file(deploy_dir() / ".env.example").at("ACTORS")));
  for (const char* name : {"learner", "actor", "evaluator"}) {
    const auto& k = by_name.at(name);
    const auto& s = c.services.at(name);
    EXPECT_EQ(k.image, s.image) << name;
    EXPECT_EQ(k.args, s.command) << name << ": k8s runs '" << join(k.args) << "', compose '"
                                 << join(s.command) << "'";
  }
  const auto& kl = by_name.at("learner");
  EXPECT_EQ(std::set<int>(kl.ports.begin(), kl.ports.end()),
            std::set<int>(c.services.at("learner").container_ports.begin(),
                          c.services.at("learner").container_ports.end()));
  ASSERT_FALSE(kl.probes.empty());
  for (const auto& p : kl.probes) EXPECT_EQ(p, c.services.at("learner").healthcheck);
  // The Service `learner` (the name actors connect to) exposes the same ports.
  bool found = false;
  for (const auto& d : docs) {
    if (d["kind"].as<std::string>() != "Service" ||
        d["metadata"]["name"].as<std::string>() != "learner")
      continue;
    found = true;
    std::set<int> ports;
    for (const auto& p : d["spec"]["ports"]) ports.insert(p["port"].as<int>());
    EXPECT_EQ(ports, (std::set<int>{5555, 5556, 5557, 9100}));
  }
  EXPECT_TRUE(found) << "no Service named learner in deploy/k8s";
  // A volume for runs: the StatefulSet's claim template, mounted by both containers.
  bool claim = false;
  for (const auto& d : docs) {
    if (d["kind"].as<std::string>() == "StatefulSet")
      claim = d["spec"]["volumeClaimTemplates"][0]["metadata"]["name"].as<std::string>() == "runs";
  }
  EXPECT_TRUE(claim);
}

// CURVE by default: the keygen service fills the keys volume before any
// peer starts; every fleet socket is a CURVE server or client of those keys,
// and no command asks for an open bind.
TEST(Compose, EveryFleetSocketRunsCurveWithTheKeygenServicesKeys) {
  const Compose c = load_compose();
  EXPECT_EQ(c.services.at("keygen").command,
            (Argv{"freefloat", "keygen", "--fleet", "/keys", "--actors", "16"}));
  EXPECT_EQ(c.services.at("keygen").node["volumes"][0].as<std::string>(), "keys:/keys");
  EXPECT_TRUE(c.root["volumes"]["keys"]);
  const std::map<std::string, std::vector<std::string>> keys{
      {"learner",
       {"--curve-server-key", "/keys/learner.secret", "--curve-authorized", "/keys/authorized"}},
      {"actor",
       {"--curve-client-key", "/keys/actor-1.secret", "--curve-server-key",
        "/keys/learner.public"}},
      {"evaluator",
       {"--curve-client-key", "/keys/evaluator.secret", "--curve-server-key",
        "/keys/learner.public"}},
      {"bridge",
       {"--curve-server-key", "/keys/bridge.secret", "--curve-authorized", "/keys/bridge-clients",
        "--learner-curve-client-key", "/keys/bridge.secret", "--learner-curve-server-key",
        "/keys/learner.public"}}};
  for (const auto& [name, flags] : keys) {
    const Argv& cmd = c.services.at(name).command;
    EXPECT_EQ(std::find(cmd.begin(), cmd.end(), "--insecure"), cmd.end())
        << name << ": " << join(cmd);
    for (std::size_t i = 0; i < flags.size(); i += 2) {
      const auto at = std::find(cmd.begin(), cmd.end(), flags[i]);
      ASSERT_NE(at, cmd.end()) << name << " lacks " << flags[i];
      EXPECT_EQ(*(at + 1), flags[i + 1]) << name;
    }
    EXPECT_EQ(c.services.at(name).node["depends_on"]["keygen"]["condition"].as<std::string>(),
              "service_completed_successfully")
        << name;
    bool mounted = false;
    for (const auto& v : c.services.at(name).node["volumes"])
      mounted |= v.as<std::string>() == "keys:/keys:ro";
    EXPECT_TRUE(mounted) << name << " does not mount the keys volume read-only";
  }
  const Argv& hc = c.services.at("learner").healthcheck;
  EXPECT_NE(std::find(hc.begin(), hc.end(), "/keys/learner.secret"), hc.end()) << join(hc);
}

// The secrets override: the same command lines, each /keys/NAME path a secret.
TEST(Compose, SecretsOverrideIsTheBaseCommandLinesWithSecretPaths) {
  const Compose base = load_compose();
  const Compose curve = load_compose({}, deploy_dir() / "docker-compose.curve.yml");
  const std::vector<std::pair<std::string, std::string>> secret_of{
      {"/keys/learner.secret", "/run/secrets/learner_secret"},
      {"/keys/learner.public", "/run/secrets/learner_public"},
      {"/keys/authorized", "/run/secrets/curve_authorized"},
      {"/keys/actor-1.secret", "/run/secrets/actor_secret"},
      {"/keys/evaluator.secret", "/run/secrets/evaluator_secret"},
      {"/keys/bridge.secret", "/run/secrets/bridge_secret"},
      {"/keys/bridge-clients", "/run/secrets/bridge_clients"}};
  const auto with_secrets = [&](Argv argv) {
    for (auto& a : argv) {
      for (const auto& [path, secret] : secret_of) {
        if (a == path) a = secret;
      }
    }
    return argv;
  };
  for (const char* name : {"learner", "actor", "evaluator", "bridge"}) {
    EXPECT_EQ(curve.services.at(name).command, with_secrets(base.services.at(name).command))
        << name << ": " << join(curve.services.at(name).command);
  }
  EXPECT_EQ(curve.services.at("learner").healthcheck,
            with_secrets(base.services.at("learner").healthcheck));
  for (const char* secret : {"learner_secret", "learner_public", "actor_secret", "evaluator_secret",
                             "curve_authorized", "bridge_secret", "bridge_clients"})
    EXPECT_TRUE(curve.root["secrets"][secret]) << secret;
}

// Every `freefloat ...` command of the compose file and the manifests, with
// the names of the services mapped to an unroutable address and the container
// paths to this host's.
struct NamedCommand {
  std::string where;
  Argv argv;
  std::map<std::string, std::string> env;
};

std::vector<NamedCommand> all_commands() {
  std::vector<NamedCommand> out;
  const Compose c = load_compose();
  for (const auto& [name, s] : c.services) {
    if (!s.command.empty() && s.command[0] == "freefloat")
      out.push_back({"compose " + name, s.command, s.environment});
    if (!s.healthcheck.empty())
      out.push_back({"compose " + name + " healthcheck", s.healthcheck, {}});
  }
  for (const auto& k : k8s_containers(load_k8s_documents())) {
    out.push_back({"k8s " + k.name, k.args, {}});
    for (const auto& p : k.probes) out.push_back({"k8s " + k.name + " probe", p, {}});
  }
  return out;
}

TEST(Commands, EveryFreefloatCommandLineIsAcceptedByTheBinarysParser) {
  TempDir tmp("ff-deploy-cmds");
  const fs::path bin = binary_dir(tmp.path());
  // A config the parser accepts as a path but the learner refuses at once,
  // before binding anything: the learner then exits 1 with our message.
  const fs::path bad_config = tmp.path() / "train.yaml";
  std::ofstream(bad_config) << "not_a_config_key: 1\n";
  // The compose secrets, made as docs/deployment.md says: freefloat keygen --fleet.
  const fs::path keys = tmp.path() / "keys";
  Process kg({(bin / "freefloat").string(), "keygen", "--fleet", keys.string(), "--actors", "2"},
             {}, tmp.path() / "keygen.log");
  ASSERT_EQ(kg.wait_for(std::chrono::seconds(10)).exit_code, 0)
      << read_text(tmp.path() / "keygen.log");
  // "/keys" first: the later rules put paths under `keys` that it must not touch.
  const std::vector<std::pair<std::string, std::string>> repl{
      {"/keys", keys.string()},
      {"/run/secrets/learner_secret", (keys / "learner.secret").string()},
      {"/run/secrets/learner_public", (keys / "learner.public").string()},
      {"/run/secrets/actor_secret", (keys / "actor-1.secret").string()},
      {"/run/secrets/evaluator_secret", (keys / "evaluator.secret").string()},
      {"/run/secrets/curve_authorized", (keys / "authorized").string()},
      {"/config/train.yaml", bad_config.string()},
      {"/runs/", (tmp.path() / "runs").string() + "/"},
      {"/opt/freefloat/", source_dir().string() + "/"},  // the image's copy of configs/
      {"learner:", "192.0.2.1:"},                        // TEST-NET-1: connects go nowhere
      {"robot-sim-a:", "192.0.2.1:"},
      {"robot-sim-b:", "192.0.2.1:"},
      {"0.0.0.0", "127.0.0.1"}};  // robot-sim binds: keep this host's ports private
  const auto commands = all_commands();
  ASSERT_GE(commands.size(), 8u);
  std::vector<std::unique_ptr<Process>> procs;
  for (std::size_t i = 0; i < commands.size(); ++i) {
    Argv argv{"sh", (source_dir() / "docker" / "entrypoint.sh").string()};
    for (const auto& a : localize(commands[i].argv, repl)) argv.push_back(a);
    auto env = commands[i].env;
    env["PATH"] = path_with(bin);
    procs.push_back(
        std::make_unique<Process>(argv, env, tmp.path() / ("cmd" + std::to_string(i) + ".log")));
  }
  // One deadline for all: they run side by side.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(3500);
  for (std::size_t i = 0; i < commands.size(); ++i) {
    // A parse error ends the process at once; one that parsed either runs on
    // (services) or fails in its callback with "freefloat: error:".
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    const bool learner = commands[i].argv.size() > 1 && commands[i].argv[1] == "learner";
    // A learner must end by itself (at its config): on a loaded host, or
    // under a sanitizer, starting up can take longer than the shared deadline.
    const ProcessResult r = procs[i]->wait_for(
        learner ? std::chrono::milliseconds(60000) : std::max(left, std::chrono::milliseconds(0)));
    const std::string what = commands[i].where + ": " + join(commands[i].argv) + "\n" + r.output;
    if (learner) {
      // Refused at its config, before binding anything.
      EXPECT_FALSE(r.timed_out) << what;
      EXPECT_NE(r.output.find("not_a_config_key"), std::string::npos)
          << "learner did not reach its config: " << what;
    }
    if (r.timed_out) continue;
    EXPECT_FALSE(r.exit_code >= 100 && r.exit_code <= 114)
        << "CLI11 parse error " << r.exit_code << " in " << what;
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << what;
    if (r.exit_code == 1) {
      EXPECT_NE(r.output.find("freefloat: error:"), std::string::npos) << what;
    }
  }
}

TEST(Commands, ParserCheckCatchesARenamedFlag) {
  TempDir tmp("ff-deploy-neg");
  const fs::path bin = binary_dir(tmp.path());
  Process p({"sh", (source_dir() / "docker" / "entrypoint.sh").string(), "freefloat", "actor",
             "--learner", "192.0.2.1:5555", "--envz", "4"},
            {{"PATH", path_with(bin)}, {"FREEFLOAT_ACTOR_ID", "3"}}, tmp.path() / "neg.log");
  const ProcessResult r = p.wait_for(std::chrono::seconds(10));
  ASSERT_FALSE(r.timed_out);
  EXPECT_GE(r.exit_code, 100);
  EXPECT_LE(r.exit_code, 114);
}

TEST(Entrypoint, GivesScaledActorsAnIdAndLeavesOtherCommandsAlone) {
  TempDir tmp("ff-entry");
  const fs::path fake = tmp.path() / "fakebin";
  fs::create_directories(fake);
  // A stand-in `freefloat` that prints its arguments.
  std::ofstream(fake / "freefloat") << "#!/bin/sh\necho \"$@\"\n";
  fs::permissions(fake / "freefloat", fs::perms::owner_all);
  const auto run = [&](const Argv& args, std::map<std::string, std::string> env) {
    Argv argv{"sh", (source_dir() / "docker" / "entrypoint.sh").string()};
    argv.insert(argv.end(), args.begin(), args.end());
    env["PATH"] = path_with(fake);
    Process p(argv, env, tmp.path() / "entry.log");
    return p.wait_for(std::chrono::seconds(10));
  };
  auto r = run({"freefloat", "actor", "--learner", "learner:5555"}, {{"FREEFLOAT_ACTOR_ID", "12"}});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("actor --learner learner:5555 --id 12"), std::string::npos) << r.output;
  r = run({"freefloat", "actor", "--id", "5"}, {{"FREEFLOAT_ACTOR_ID", "12"}});
  EXPECT_NE(r.output.find("actor --id 5\n"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("--id 12"), std::string::npos) << r.output;
  // Not a number (compose passes swarm's template literally): the address decides.
  r = run({"freefloat", "actor"}, {{"FREEFLOAT_ACTOR_ID", "{{.Task.Slot}}"}});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("actor --id "), std::string::npos) << r.output;
  r = run({"freefloat", "learner", "--config", "x"}, {});
  EXPECT_NE(r.output.find("learner --config x\n"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("--id"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace freefloat::deploy_test
