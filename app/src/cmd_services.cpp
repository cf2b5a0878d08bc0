// Cluster services (docs/operations.md): `learner`, `actor`,
// `evaluator`, and the tools `status` and `pull`. `train` (cmd_training.cpp)
// starts all three services as child processes of this binary.
#include "commands.hpp"

#include "freefloat/common/log_stamp.hpp"

#include "freefloat/client/client.hpp"
#include "freefloat/common/address.hpp"
#include "freefloat/services/actor_service.hpp"
#include "freefloat/services/evaluator_service.hpp"
#include "freefloat/services/learner_service.hpp"
#include "freefloat/services/local_cluster.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/curve.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <thread>
#include <vector>

#include <csignal>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

namespace freefloat::app {

namespace {

// --metrics PORT or HOST:PORT (PORT 0: any free) -> (host, port).
std::pair<std::string, std::uint16_t> metrics_address(const std::string& text,
                                                      const std::string& default_host) {
  const auto colon = text.rfind(':');
  const std::string port_text = colon == std::string::npos ? text : text.substr(colon + 1);
  const std::string host = colon == std::string::npos ? default_host : text.substr(0, colon);
  try {
    std::size_t used = 0;
    const long port = std::stol(port_text, &used);
    if (used != port_text.size() || port < 0 || port > 65535) throw std::out_of_range("port");
    return {host, static_cast<std::uint16_t>(port)};
  } catch (const std::exception&) {
    throw std::invalid_argument("--metrics '" + text +
                                "': expected PORT or HOST:PORT with PORT in 0..65535 (0: any)");
  }
}

// POSIX signal handlers cannot reach anything else: this flag only asks the
// running service loop to stop at its next iteration.
services::StopFlag& service_stop_flag() {
  static services::StopFlag flag{false};
  return flag;
}
extern "C" void handle_service_signal(int) { service_stop_flag().store(true); }
void install_stop_handlers() {
  std::signal(SIGINT, handle_service_signal);
  std::signal(SIGTERM, handle_service_signal);
}

struct AddressArgs {
  std::string learner;  // HOST[:BASE]
  std::string ingest, broadcast, requests;
};

void add_address_options(CLI::App* cmd, AddressArgs& a, bool bind) {
  const std::string verb = bind ? "Bind" : "Connect";
  cmd->add_option("--ingest", a.ingest, verb + " address of the transition ingest (PULL)");
  cmd->add_option("--broadcast", a.broadcast, verb + " address of the weights broadcast (PUB)");
  cmd->add_option("--requests", a.requests, verb + " address of the request socket (REP)");
}

// --learner HOST[:BASE] gives all three; explicit addresses override it.
services::ClusterAddresses resolve(const AddressArgs& a, bool bind) {
  services::ClusterAddresses r =
      a.learner.empty() ? services::ClusterAddresses{} : services::addresses_for_host(a.learner);
  if (!a.ingest.empty()) r.ingest = a.ingest;
  if (!a.broadcast.empty()) r.broadcast = a.broadcast;
  if (!a.requests.empty()) r.requests = a.requests;
  for (auto* s : {&r.ingest, &r.broadcast, &r.requests}) {
    *s = (bind ? common::parse_address(*s) : common::parse_connect_address(*s)).to_string();
  }
  return r;
}

// CURVE flags of the connecting tools (actor, status, pull): both or none.
struct ClientCurveArgs {
  std::string client_key;  // this client's .secret file
  std::string server_key;  // the learner's .public file
};

void add_client_curve_options(CLI::App* cmd, ClientCurveArgs& c) {
  cmd->add_option("--curve-client-key", c.client_key,
                  "CURVE: this client's secret key file (freefloat keygen; mode 0600)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--curve-server-key", c.server_key,
                  "CURVE: the learner's public key file (NAME.public)")
      ->check(CLI::ExistingFile);
}

transport::SocketOptions client_socket(const ClientCurveArgs& c) {
  transport::SocketOptions s;
  s.curve_client = transport::read_client_keys(c.client_key, c.server_key);
  return s;
}

struct LearnerArgs {
  std::string config_path, run_dir, metrics = "127.0.0.1:0";
  AddressArgs addr;
  bool allow_remote = false;
  bool insecure = false;
  bool resume = false;
  bool resume_if_checkpoint = false;
  std::int64_t publish_every = 100;
  std::string curve_server_key, curve_authorized;
  std::int64_t max_env_steps = -1;  // -1: the config's
  double max_minutes = -1.0;
  double final_evaluation_timeout = 600.0;
  int max_actors = 256;
  double forget_actors_after = 60.0;
};

void run_learner_cmd(const LearnerArgs& args) {
  services::LearnerServiceOptions o;
  namespace fs = std::filesystem;
  LearnerArgs a = args;
  // For a supervisor that restarts the same command (docker compose): the
  // first start has no checkpoint and begins the run from --config.
  if (a.resume_if_checkpoint && !training::list_checkpoints(a.run_dir).empty()) a.resume = true;
  if (a.resume) {
    // A resumed run keeps its own config: the hash in every header and checkpoint.
    const std::string own = (fs::path(a.run_dir) / "config.yaml").string();
    if (!fs::exists(own))
      throw std::invalid_argument("--resume " + a.run_dir +
                                  ": no config.yaml there (is it a run directory?)");
    o.config = training::load_train_config(own);
    if (!a.config_path.empty() && training::config_hash(training::load_train_config(
                                      a.config_path)) != training::config_hash(o.config)) {
      throw std::invalid_argument("--config " + a.config_path + " differs from the run's own " +
                                  own + "; a resumed run keeps its config (leave --config out)");
    }
  } else {
    if (a.config_path.empty())
      throw std::invalid_argument(
          "learner: --config FILE is required (or --resume a run directory)");
    o.config = training::load_train_config(a.config_path);
  }
  o.resume = a.resume;
  if (a.curve_server_key.empty() != a.curve_authorized.empty()) {
    throw std::invalid_argument(
        "CURVE on the learner needs both --curve-server-key (its .secret file) and "
        "--curve-authorized (allow-list file or directory of client .public files)");
  }
  if (!a.curve_server_key.empty()) {
    o.curve = transport::read_keypair(a.curve_server_key);
    o.curve_authorized = transport::read_authorized_keys(a.curve_authorized);
  }
  o.run_dir = a.run_dir;
  o.bind = resolve(a.addr, true);
  const auto [metrics_host, metrics_port] = metrics_address(a.metrics, o.metrics_host);
  o.metrics_host = metrics_host;
  o.metrics_port = metrics_port;
  common::require_curve_for_remote("learner", a.allow_remote, o.curve.has_value(), a.insecure);
  o.allow_remote = a.allow_remote;
  o.publish_every_updates = a.publish_every;
  if (a.max_env_steps >= 0) o.max_env_steps = a.max_env_steps;
  if (a.max_minutes >= 0) o.max_minutes = a.max_minutes;
  o.final_evaluation_timeout_s = a.final_evaluation_timeout;
  o.max_actors = a.max_actors;
  o.forget_actor_after_s = a.forget_actors_after;
  o.stop = &service_stop_flag();
  install_stop_handlers();
  const common::StampedLines stamped(std::cerr);
  services::run_learner(o);
}

// The --metrics / --allow-remote-metrics pair of the actor and the evaluator.
struct ServiceMetricsArgs {
  std::string address;  // "": no metrics server
  bool allow_remote = false;
};

void add_service_metrics_options(CLI::App* cmd, ServiceMetricsArgs& m) {
  cmd->add_option("--metrics", m.address,
                  "Prometheus /metrics, /healthz, /readyz on HOST:PORT or PORT (0: any; "
                  "default: none)");
  cmd->add_flag("--allow-remote-metrics", m.allow_remote,
                "Permit a non-loopback --metrics host (metrics carry no commands)");
}

template <class ServiceOptions>
void apply_service_metrics(const ServiceMetricsArgs& m, ServiceOptions& o) {
  if (m.address.empty()) return;
  const auto [host, port] = metrics_address(m.address, o.metrics_host);
  o.metrics_host = host;
  o.metrics_port = port;
  o.metrics_allow_remote = m.allow_remote;
}

struct ActorArgs {
  AddressArgs addr;
  ClientCurveArgs curve;
  std::uint32_t id = 0;
  int fleet_size = 1;
  int envs = 0;
  std::size_t batch = 64;
  std::size_t queue = 64;
  std::uint64_t window = 4;
  std::int64_t max_env_steps = 0;
  ServiceMetricsArgs metrics;
};

struct BenchClusterArgs {
  std::string config_path;
  std::vector<int> actors;  // empty: 1 .. hardware threads
  int envs = 0;             // per actor; 0: the config's envs / K
  double seconds = 10.0;
  double warmup = 3.0;
  bool learn = false;
  std::string work_dir;
};

void register_bench_cluster(CLI::App& bench) {
  auto a = std::make_shared<BenchClusterArgs>();
  CLI::App* b = bench.add_subcommand(
      "cluster", "Env steps/s of a local learner + K actors, one JSON line per K");
  b->add_option("--config", a->config_path,
                "Training config (default: configs/random-target-learning.yaml if present, else "
                "the built-in default)")
      ->check(CLI::ExistingFile);
  b->add_option("--actors", a->actors, "Actor counts to measure (default 1 .. cores)")
      ->check(CLI::Range(1, 1024));
  b->add_option("--envs", a->envs, "Envs per actor (default: config envs / K)")
      ->check(CLI::Range(1, 4096));
  b->add_option("--seconds", a->seconds, "Measured window per actor count")
      ->check(CLI::Range(0.5, 3600.0));
  b->add_option("--warmup", a->warmup, "Seconds after every actor has joined, before measuring")
      ->check(CLI::Range(0.0, 600.0));
  b->add_flag("--learn", a->learn,
              "Run updates at the config's ratio (default: ingest only, collection throughput)");
  b->add_option("--work-dir", a->work_dir, "Run directories go here (default: a temp dir)");
  b->callback([a] {
    namespace fs = std::filesystem;
    services::LocalClusterOptions o;
    std::string config_path = a->config_path;
    if (config_path.empty() && fs::exists("configs/random-target-learning.yaml"))
      config_path = "configs/random-target-learning.yaml";
    o.config = config_path.empty() ? training::default_train_config()
                                   : training::load_train_config(config_path);
    std::vector<int> counts = a->actors;
    if (counts.empty()) {
      const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      for (int k = 1; k <= cores; ++k) counts.push_back(k);
    }
    const fs::path root =
        a->work_dir.empty()
            ? fs::temp_directory_path() / ("freefloat-bench-cluster-" + std::to_string(::getpid()))
            : fs::path(a->work_dir);
    for (const int k : counts) {
      o.actors = k;
      o.envs_per_actor = a->envs;
      o.run_dir = (root / ("k" + std::to_string(k))).string();
      const services::ClusterRate r = services::measure_cluster(o, a->warmup, a->seconds, a->learn);
      nlohmann::json j;
      j["bench"] = "cluster";
      j["config"] = config_path.empty() ? "default" : config_path;
      j["scenario"] = o.config.scenario.name;
      j["actors"] = r.actors;
      j["envs_per_actor"] = r.envs_per_actor;
      j["learn"] = a->learn;
      j["seconds"] = r.seconds;
      j["env_steps"] = r.env_steps;
      j["env_steps_per_s"] = r.env_steps_per_s;
      j["updates_per_s"] = r.updates_per_s;
      j["hardware_threads"] = std::thread::hardware_concurrency();
      std::cout << j.dump() << std::endl;
    }
    if (a->work_dir.empty()) fs::remove_all(root);
  });
}

// `freefloat learner`: the cluster learner's flags (docs/operations.md).
void add_learner_command(CLI::App& app) {
  auto a = std::make_shared<LearnerArgs>();
  CLI::App* cmd = app.add_subcommand(
      "learner", "Cluster learner: replay + DDPG/TD3 behind ingest/broadcast/request sockets");
  cmd->add_option("--config", a->config_path,
                  "Training config YAML (docs/configuration.md); required unless --resume")
      ->check(CLI::ExistingFile);
  cmd->add_option("--run-dir", a->run_dir, "Run directory (snapshots, metrics, eval)")->required();
  cmd->add_flag("--resume", a->resume,
                "Continue RUN_DIR from its newest good checkpoint (its own config.yaml, the "
                "same ports)");
  cmd->add_flag("--resume-if-checkpoint", a->resume_if_checkpoint,
                "--resume when RUN_DIR has a checkpoint, else start the run from --config "
                "(for a supervisor that restarts the same command)");
  cmd->add_option("--curve-server-key", a->curve_server_key,
                  "CURVE: the learner's secret key file (freefloat keygen; mode 0600)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--curve-authorized", a->curve_authorized,
                  "CURVE: admitted client keys, an allow-list file or a directory of *.public")
      ->check(CLI::ExistingPath);
  cmd->add_option("--learner", a->addr.learner,
                  "Bind HOST[:BASE]: ingest BASE, broadcast BASE+1, requests BASE+2 (default "
                  "127.0.0.1:5555)");
  add_address_options(cmd, a->addr, true);
  cmd->add_option("--metrics", a->metrics, "Prometheus /metrics HOST:PORT or PORT (0: any)");
  cmd->add_flag("--allow-remote", a->allow_remote,
                "Permit binding non-loopback addresses (needs the CURVE keys, or --insecure)");
  cmd->add_flag("--insecure", a->insecure,
                "With --allow-remote and no CURVE keys: run open anyway (any peer that reaches "
                "the ports can join, read the config, pull policies and send data)");
  cmd->add_option("--publish-every", a->publish_every, "Broadcast weights every N updates")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-actors", a->max_actors,
                  "Actor ids to keep state and metrics for; a new id beyond them replaces "
                  "one silent for --forget-actors-after, or its batches are refused (counted)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--forget-actors-after", a->forget_actors_after,
                  "Seconds of silence after which an actor's place may go to a new id")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--max-env-steps", a->max_env_steps,
                  "Env-step budget of the whole run, resumed steps included (default: the "
                  "config's; 0 = unlimited); config.yaml is not changed")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-minutes", a->max_minutes,
                  "Learner wall-time budget of the whole run, summed over resumes (default: the "
                  "config's; 0 = unlimited)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--final-evaluation-timeout", a->final_evaluation_timeout,
                  "Seconds to wait at the end of the run for an attached evaluator's score of "
                  "the final snapshot (0: do not wait)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  cmd->callback([a] { run_learner_cmd(*a); });
}

// `freefloat actor`: one actor process.
void add_actor_command(CLI::App& app) {
  auto a = std::make_shared<ActorArgs>();
  CLI::App* cmd =
      app.add_subcommand("actor", "Cluster actor: steps envs with the learner's newest weights");
  cmd->add_option("--learner", a->addr.learner,
                  "Learner HOST[:BASE] (ports BASE..BASE+2, default 5555)");
  add_address_options(cmd, a->addr, false);
  cmd->add_option("--id", a->id, "Actor id (seed stream derive_seed(run seed, id))")
      ->required()
      ->check(CLI::Range(0, static_cast<int>(transport::kMaxActorId)));
  cmd->add_option("--fleet-size", a->fleet_size,
                  "Actors in the run (K): this one does random_steps / K of the warm-up")
      ->check(CLI::Range(1, static_cast<int>(transport::kMaxActorId) + 1));
  add_client_curve_options(cmd, a->curve);
  cmd->add_option("--envs", a->envs, "Environments (default: the run config's)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--batch", a->batch, "Transitions per batch")
      ->check(CLI::Range(1, static_cast<int>(transport::kMaxBatchTransitions)));
  cmd->add_option("--queue", a->queue, "Batches held while the learner is away")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--window", a->window,
                  "Frames the learner may have unacknowledged before stepping waits (0: off)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--max-env-steps", a->max_env_steps, "Stop after N env steps (0: never)")
      ->check(CLI::NonNegativeNumber);
  add_service_metrics_options(cmd, a->metrics);
  cmd->callback([a] {
    services::ActorServiceOptions o;
    o.learner = resolve(a->addr, false);
    o.socket = client_socket(a->curve);
    o.fleet_size = a->fleet_size;
    o.actor_id = a->id;
    o.envs = a->envs;
    o.batch_transitions = a->batch;
    o.queue_frames = a->queue;
    o.window_frames = a->window;
    o.max_env_steps = a->max_env_steps;
    apply_service_metrics(a->metrics, o);
    o.stop = &service_stop_flag();
    install_stop_handlers();
    const common::StampedLines stamped(std::cerr);
    services::run_actor(o);
  });
}

// `freefloat evaluator`: scores a running learner's snapshots.
void add_evaluator_command(CLI::App& app) {
  auto addr = std::make_shared<AddressArgs>();
  auto curve = std::make_shared<ClientCurveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "evaluator",
      "Cluster evaluator: scores each new snapshot of a running learner on the run's fixed "
      "suite and reports it back (no shared folder)");
  add_client_curve_options(cmd, *curve);
  cmd->add_option("--learner", addr->learner,
                  "Learner HOST[:BASE] (requests at BASE+2; default 127.0.0.1:5555)");
  cmd->add_option("--requests", addr->requests, "The learner's request address (overrides)");
  auto metrics = std::make_shared<ServiceMetricsArgs>();
  add_service_metrics_options(cmd, *metrics);
  cmd->callback([addr, curve, metrics] {
    services::EvaluatorServiceOptions o;
    o.requests = resolve(*addr, false).requests;
    o.socket = client_socket(*curve);
    apply_service_metrics(*metrics, o);
    o.stop = &service_stop_flag();
    install_stop_handlers();
    const common::StampedLines stamped(std::cerr);
    services::run_evaluator(o);
  });
}

// `freefloat status`: a running learner's state.
void add_status_command(CLI::App& app) {
  auto addr = std::make_shared<AddressArgs>();
  auto curve = std::make_shared<ClientCurveArgs>();
  CLI::App* cmd = app.add_subcommand("status", "A running learner's state, as a table");
  cmd->add_option("--learner", addr->learner, "Learner HOST[:BASE] (requests at BASE+2)");
  cmd->add_option("--requests", addr->requests, "The learner's request address (overrides)");
  add_client_curve_options(cmd, *curve);
  auto timeout_ms = std::make_shared<int>(1000);
  cmd->add_option("--timeout-ms", *timeout_ms, "Wait per attempt (3 attempts) for the answer")
      ->check(CLI::Range(1, 600000));
  cmd->callback([addr, curve, timeout_ms] {
    std::cout << client::status_table(client::query_status(resolve(*addr, false).requests,
                                                           std::chrono::milliseconds(*timeout_ms),
                                                           client_socket(*curve)));
  });
}

// `freefloat pull`: a snapshot from a running learner.
void add_pull_command(CLI::App& app) {
  auto addr = std::make_shared<AddressArgs>();
  auto out = std::make_shared<std::string>();
  auto version = std::make_shared<std::uint64_t>(0);
  auto curve = std::make_shared<ClientCurveArgs>();
  CLI::App* cmd = app.add_subcommand("pull", "Fetch a snapshot from a running learner");
  add_client_curve_options(cmd, *curve);
  cmd->add_option("--learner", addr->learner, "Learner HOST[:BASE] (requests at BASE+2)");
  cmd->add_option("--requests", addr->requests, "The learner's request address (overrides)");
  cmd->add_option("--out", *out, "Snapshot file to write")->required();
  auto best = std::make_shared<bool>(false);
  CLI::Option* version_option =
      cmd->add_option("--version", *version, "Snapshot version (default: the latest)");
  cmd->add_flag("--best", *best,
                "The run's best-ranked snapshot on its own evaluation suite (snapshots/best)")
      ->excludes(version_option);
  auto timeout_ms = std::make_shared<int>(5000);
  cmd->add_option("--timeout-ms", *timeout_ms, "Wait per attempt (3 attempts) for the snapshot")
      ->check(CLI::Range(1, 600000));
  cmd->callback([addr, out, version, best, curve, timeout_ms] {
    const std::uint64_t v = client::pull_snapshot(
        resolve(*addr, false).requests, *out, {.version = *version, .best = *best},
        client_socket(*curve), std::chrono::milliseconds(*timeout_ms));
    std::cout << "wrote " << *out << " (policy version " << v << (*best ? ", the run's best" : "")
              << ")\n";
  });
}
}  // namespace

void register_services_commands(CLI::App& app) {
  add_learner_command(app);
  add_actor_command(app);
  add_evaluator_command(app);
  add_status_command(app);
  add_pull_command(app);
  register_bench_cluster(*app.get_subcommand("bench"));
}

}  // namespace freefloat::app
