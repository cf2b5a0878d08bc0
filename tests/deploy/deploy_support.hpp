// Helpers of the deployment tests (tests/deploy): read deploy/docker-compose.yml
// and deploy/k8s/*.yaml into command lines, resolve compose's ${VAR:-default}
// interpolation, and run a command line as a local process with a timeout.
//
//   Compose c = load_compose();                       // deploy/docker-compose.yml
//   auto argv = c.services.at("learner").command;     // interpolated from .env.example
//   auto r = run_process(argv, env, std::chrono::seconds(2), "/tmp/log");
//
// Header-only so the fast and the slow test executables share it.
#pragma once

#include "freefloat/common/child_process.hpp"

#include <yaml-cpp/yaml.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::deploy_test {

namespace fs = std::filesystem;

inline fs::path source_dir() { return fs::path(FREEFLOAT_SOURCE_DIR); }
inline fs::path deploy_dir() { return source_dir() / "deploy"; }

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// KEY=VALUE lines of an env file (compose's .env syntax without quotes).
// The freefloat_* metric names a PromQL text (alert rules, dashboard
// queries) mentions, without the label sets.
inline std::set<std::string> monitored_metrics(const std::string& text) {
  std::set<std::string> names;
  const std::regex name(R"(freefloat_[a-z0-9_]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), name); it != std::sregex_iterator();
       ++it)
    names.insert(it->str());
  return names;
}

inline std::map<std::string, std::string> read_env_file(const fs::path& p) {
  std::map<std::string, std::string> env;
  std::istringstream in(read_text(p));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw std::runtime_error(p.string() + ": not KEY=VALUE: " + line);
    env[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return env;
}

// Every ${VAR:-default} / ${VAR} of a text, in order of appearance.
struct Interpolation {
  std::string name, fallback;
  bool has_fallback = false;
};
inline std::vector<Interpolation> interpolations(const std::string& text) {
  std::vector<Interpolation> out;
  static const std::regex re(R"(\$\{([A-Za-z_][A-Za-z0-9_]*)(:-([^}]*))?\})");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator();
       ++it) {
    out.push_back({(*it)[1].str(), (*it)[3].str(), (*it)[2].matched});
  }
  return out;
}

// Compose's interpolation: ${VAR:-d} is env[VAR] when set and non-empty, else d.
inline std::string interpolate(const std::string& s,
                               const std::map<std::string, std::string>& env) {
  static const std::regex re(R"(\$\{([A-Za-z_][A-Za-z0-9_]*)(:-([^}]*))?\})");
  std::string out;
  std::size_t last = 0;
  for (auto it = std::sregex_iterator(s.begin(), s.end(), re); it != std::sregex_iterator(); ++it) {
    out += s.substr(last, static_cast<std::size_t>(it->position()) - last);
    const auto e = env.find((*it)[1].str());
    if (e != env.end() && !e->second.empty()) {
      out += e->second;
    } else if ((*it)[2].matched) {
      out += (*it)[3].str();
    } else {
      throw std::runtime_error("compose variable ${" + (*it)[1].str() +
                               "} has no default and is not in the env file");
    }
    last = static_cast<std::size_t>(it->position() + it->length());
  }
  return out + s.substr(last);
}

using Argv = std::vector<std::string>;

inline Argv sequence_of_strings(const YAML::Node& n, const std::string& what) {
  if (!n.IsSequence()) throw std::runtime_error(what + " is not a YAML sequence");
  Argv v;
  for (const auto& x : n) v.push_back(x.as<std::string>());
  return v;
}

struct ComposeService {
  std::string image;
  Argv command;      // interpolated
  Argv healthcheck;  // interpolated, without the leading "CMD"; empty if none
  std::vector<std::string> profiles;
  std::map<std::string, std::string> environment;
  std::vector<int> container_ports;  // targets of `ports:` ("host:a-b:c-d" expanded)
  YAML::Node node;
};
struct Compose {
  std::map<std::string, ComposeService> services;
  YAML::Node root;
};

// yaml-cpp has no YAML merge keys (<<): merge the anchored map in by hand.
inline YAML::Node merged(const YAML::Node& service) {
  YAML::Node out(YAML::NodeType::Map);
  if (service["<<"]) {
    for (const auto& kv : service["<<"]) out[kv.first.as<std::string>()] = kv.second;
  }
  for (const auto& kv : service) {
    if (kv.first.as<std::string>() != "<<") out[kv.first.as<std::string>()] = kv.second;
  }
  return out;
}

// "127.0.0.1:5555-5557:5555-5557" / "9100:9100" / "9100" -> container ports.
inline std::vector<int> container_ports_of(const std::string& spec) {
  const auto colon = spec.rfind(':');
  const std::string target = colon == std::string::npos ? spec : spec.substr(colon + 1);
  const auto dash = target.find('-');
  const int lo = std::stoi(target.substr(0, dash));
  const int hi = dash == std::string::npos ? lo : std::stoi(target.substr(dash + 1));
  std::vector<int> v;
  for (int p = lo; p <= hi; ++p) v.push_back(p);
  return v;
}

// `overrides` play the part of variables set in the shell (they win over the file).
inline Compose load_compose(const std::map<std::string, std::string>& overrides = {},
                            const fs::path& file = deploy_dir() / "docker-compose.yml",
                            const fs::path& env_file = deploy_dir() / ".env.example") {
  auto env = read_env_file(env_file);
  for (const auto& [k, v] : overrides) env[k] = v;
  Compose c;
  c.root = YAML::LoadFile(file.string());
  for (const auto& kv : c.root["services"]) {
    const std::string name = kv.first.as<std::string>();
    ComposeService s;
    s.node = merged(kv.second);
    if (s.node["image"]) s.image = interpolate(s.node["image"].as<std::string>(), env);
    if (s.node["command"]) {
      for (const auto& a : sequence_of_strings(s.node["command"], name + ".command"))
        s.command.push_back(interpolate(a, env));
    }
    if (s.node["healthcheck"]) {
      const Argv t = sequence_of_strings(s.node["healthcheck"]["test"], name + ".healthcheck.test");
      for (std::size_t i = 1; i < t.size(); ++i) s.healthcheck.push_back(interpolate(t[i], env));
    }
    if (s.node["profiles"])
      s.profiles = sequence_of_strings(s.node["profiles"], name + ".profiles");
    if (s.node["environment"]) {
      for (const auto& e : s.node["environment"])
        s.environment[e.first.as<std::string>()] = interpolate(e.second.as<std::string>(), env);
    }
    if (s.node["ports"]) {
      for (const auto& p : s.node["ports"]) {
        for (int port : container_ports_of(interpolate(p.as<std::string>(), env)))
          s.container_ports.push_back(port);
      }
    }
    c.services[name] = s;
  }
  return c;
}

// One container of a k8s workload, with the fields the tests compare.
struct K8sContainer {
  std::string workload_kind, workload, name, image;
  Argv args;  // command + args as the container runs them after the entrypoint
  std::vector<Argv> probes;
  std::vector<int> ports;
  int replicas = 1;
};

inline std::vector<YAML::Node> load_k8s_documents() {
  std::vector<YAML::Node> docs;
  for (const auto& e : fs::directory_iterator(deploy_dir() / "k8s")) {
    if (e.path().extension() != ".yaml" || e.path().filename() == "kustomization.yaml") continue;
    for (const auto& d : YAML::LoadAllFromFile(e.path().string())) {
      if (d.IsMap()) docs.push_back(d);
    }
  }
  return docs;
}

inline std::vector<K8sContainer> k8s_containers(const std::vector<YAML::Node>& docs) {
  std::vector<K8sContainer> out;
  for (const auto& d : docs) {
    const std::string kind = d["kind"].as<std::string>();
    if (kind != "Deployment" && kind != "StatefulSet") continue;
    for (const auto& c : d["spec"]["template"]["spec"]["containers"]) {
      K8sContainer k;
      k.workload_kind = kind;
      k.workload = d["metadata"]["name"].as<std::string>();
      k.name = c["name"].as<std::string>();
      k.image = c["image"].as<std::string>();
      k.replicas = d["spec"]["replicas"] ? d["spec"]["replicas"].as<int>() : 1;
      if (c["command"]) k.args = sequence_of_strings(c["command"], k.name + ".command");
      if (c["args"]) {
        for (const auto& a : sequence_of_strings(c["args"], k.name + ".args")) k.args.push_back(a);
      }
      for (const char* p : {"readinessProbe", "livenessProbe", "startupProbe"}) {
        if (c[p] && c[p]["exec"])
          k.probes.push_back(sequence_of_strings(c[p]["exec"]["command"], k.name + "." + p));
      }
      if (c["ports"]) {
        for (const auto& p : c["ports"]) k.ports.push_back(p["containerPort"].as<int>());
      }
      out.push_back(k);
    }
  }
  return out;
}

inline std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

// Applies textual replacements (in order) to every argument: how the tests
// turn container names and paths into this host's.
inline Argv localize(Argv argv, const std::vector<std::pair<std::string, std::string>>& repl) {
  for (auto& a : argv) {
    for (const auto& [from, to] : repl) a = replace_all(a, from, to);
  }
  return argv;
}

struct ProcessResult {
  bool timed_out = false;  // still running at the deadline (then killed)
  int exit_code = -1;      // when it exited
  int signal = 0;          // when a signal ended it (not ours)
  std::string output;      // stdout + stderr
};

// A child process with its output in `log` (common::ChildProcess, argv[0]
// looked up in PATH); the caller waits or kills it.
class Process {
 public:
  Process(const Argv& argv, const std::map<std::string, std::string>& extra_env,
          const fs::path& log)
      : process_(argv, options(extra_env, log)) {}
  pid_t pid() const { return process_.pid(); }
  bool running() { return process_.running(); }
  void kill(int sig) const { process_.signal(sig); }
  // Waits up to `timeout`; the result says whether it ended.
  ProcessResult wait_for(std::chrono::milliseconds timeout) {
    ProcessResult r;
    if (const auto status = process_.wait_for(timeout)) {
      if (*status > 128) {
        r.signal = *status - 128;
      } else {
        r.exit_code = *status;
      }
    } else {
      r.timed_out = true;
    }
    r.output = process_.log();
    return r;
  }

 private:
  static common::ChildProcessOptions options(const std::map<std::string, std::string>& extra_env,
                                             const fs::path& log) {
    common::ChildProcessOptions o = common::log_to(log.string(), false);
    o.search_path = true;
    o.environment.assign(extra_env.begin(), extra_env.end());
    return o;
  }
  common::ChildProcess process_;
};

// A directory with a `freefloat` that is the binary under test, to put first
// on PATH: the entrypoint script and the healthchecks call `freefloat`.
inline fs::path binary_dir(const fs::path& tmp) {
  const fs::path dir = tmp / "bin";
  fs::create_directories(dir);
  if (!fs::exists(dir / "freefloat")) fs::create_symlink(FREEFLOAT_BINARY, dir / "freefloat");
  return dir;
}

inline std::string path_with(const fs::path& dir) {
  const char* p = std::getenv("PATH");
  return dir.string() + ":" + (p != nullptr ? p : "/usr/bin:/bin");
}

// A fresh directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& stem) {
    std::string tmpl = (fs::temp_directory_path() / (stem + ".XXXXXX")).string();
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string join(const Argv& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

}  // namespace freefloat::deploy_test
