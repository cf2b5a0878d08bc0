// Cluster services (issue 4, docs/operations.md): `learner`, `actor`,
// `evaluator`, and the tools `status` and `pull`. `train` (cmd_training.cpp)
// starts all three services as child processes of this binary.
#include "commands.hpp"

#include "freefloat/services/actor_service.hpp"
#include "freefloat/services/client.hpp"
#include "freefloat/services/evaluator_service.hpp"
#include "freefloat/services/learner_service.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/address.hpp"

#include <csignal>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

namespace freefloat::app {

namespace {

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
    *s = (bind ? transport::parse_address(*s) : transport::parse_connect_address(*s)).to_string();
  }
  return r;
}

struct LearnerArgs {
  std::string config_path, run_dir, metrics = "127.0.0.1:0";
  AddressArgs addr;
  bool allow_remote = false;
  std::int64_t publish_every = 100;
};

void run_learner_cmd(const LearnerArgs& a) {
  services::LearnerServiceOptions o;
  o.config = training::load_train_config(a.config_path);
  o.run_dir = a.run_dir;
  o.bind = resolve(a.addr, true);
  const auto colon = a.metrics.rfind(':');
  const std::string port_text =
      colon == std::string::npos ? a.metrics : a.metrics.substr(colon + 1);
  if (colon != std::string::npos) o.metrics_host = a.metrics.substr(0, colon);
  try {
    const long port = std::stol(port_text);
    if (port < 0 || port > 65535) throw std::out_of_range("port");
    o.metrics_port = static_cast<std::uint16_t>(port);
  } catch (const std::exception&) {
    throw std::invalid_argument("--metrics '" + a.metrics +
                                "': expected PORT or HOST:PORT with PORT in 0..65535 (0: any)");
  }
  o.allow_remote = a.allow_remote;
  o.publish_every_updates = a.publish_every;
  o.stop = &service_stop_flag();
  install_stop_handlers();
  services::run_learner(o);
}

struct ActorArgs {
  AddressArgs addr;
  std::uint32_t id = 0;
  int envs = 0;
  std::size_t batch = 256;
  std::size_t queue = 64;
  std::int64_t max_env_steps = 0;
};

}  // namespace

void register_services_commands(CLI::App& app) {
  {
    auto a = std::make_shared<LearnerArgs>();
    CLI::App* cmd = app.add_subcommand(
        "learner", "Cluster learner: replay + DDPG/TD3 behind ingest/broadcast/request sockets");
    cmd->add_option("--config", a->config_path, "Training config YAML (docs/configuration.md)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--run-dir", a->run_dir, "Run directory (snapshots, metrics, eval)")
        ->required();
    cmd->add_option("--learner", a->addr.learner,
                    "Bind HOST[:BASE]: ingest BASE, broadcast BASE+1, requests BASE+2 (default "
                    "127.0.0.1:5555)");
    add_address_options(cmd, a->addr, true);
    cmd->add_option("--metrics", a->metrics, "Prometheus /metrics HOST:PORT or PORT (0: any)");
    cmd->add_flag("--allow-remote", a->allow_remote,
                  "Permit binding non-loopback addresses (use CURVE then)");
    cmd->add_option("--publish-every", a->publish_every, "Broadcast weights every N updates")
        ->check(CLI::PositiveNumber);
    cmd->callback([a] { run_learner_cmd(*a); });
  }
  {
    auto a = std::make_shared<ActorArgs>();
    CLI::App* cmd =
        app.add_subcommand("actor", "Cluster actor: steps envs with the learner's newest weights");
    cmd->add_option("--learner", a->addr.learner,
                    "Learner HOST[:BASE] (ports BASE..BASE+2, default 5555)");
    add_address_options(cmd, a->addr, false);
    cmd->add_option("--id", a->id, "Actor id (seed stream derive_seed(run seed, id))")->required();
    cmd->add_option("--envs", a->envs, "Environments (default: the run config's)")
        ->check(CLI::Range(1, 4096));
    cmd->add_option("--batch", a->batch, "Transitions per batch")->check(CLI::Range(1, 65536));
    cmd->add_option("--queue", a->queue, "Batches held while the learner is away")
        ->check(CLI::Range(1, 100000));
    cmd->add_option("--max-env-steps", a->max_env_steps, "Stop after N env steps (0: never)")
        ->check(CLI::NonNegativeNumber);
    cmd->callback([a] {
      services::ActorServiceOptions o;
      o.learner = resolve(a->addr, false);
      o.actor_id = a->id;
      o.envs = a->envs;
      o.batch_transitions = a->batch;
      o.queue_frames = a->queue;
      o.max_env_steps = a->max_env_steps;
      o.stop = &service_stop_flag();
      install_stop_handlers();
      services::run_actor(o);
    });
  }
  {
    auto run_dir = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand(
        "evaluator", "Cluster evaluator: scores each new snapshot of a run on its fixed suite");
    cmd->add_option("--run-dir", *run_dir, "Run directory to follow")->required();
    cmd->callback([run_dir] {
      services::EvaluatorServiceOptions o;
      o.run_dir = *run_dir;
      o.stop = &service_stop_flag();
      install_stop_handlers();
      services::run_evaluator(o);
    });
  }
  {
    auto addr = std::make_shared<AddressArgs>();
    CLI::App* cmd = app.add_subcommand("status", "A running learner's state, as a table");
    cmd->add_option("--learner", addr->learner, "Learner HOST[:BASE] (requests at BASE+2)");
    cmd->add_option("--requests", addr->requests, "The learner's request address (overrides)");
    cmd->callback([addr] {
      std::cout << services::status_table(services::query_status(resolve(*addr, false).requests));
    });
  }
  {
    auto addr = std::make_shared<AddressArgs>();
    auto out = std::make_shared<std::string>();
    auto version = std::make_shared<std::uint64_t>(0);
    CLI::App* cmd = app.add_subcommand("pull", "Fetch a snapshot from a running learner");
    cmd->add_option("--learner", addr->learner, "Learner HOST[:BASE] (requests at BASE+2)");
    cmd->add_option("--requests", addr->requests, "The learner's request address (overrides)");
    cmd->add_option("--out", *out, "Snapshot file to write")->required();
    cmd->add_option("--version", *version, "Snapshot version (default: the latest)");
    cmd->callback([addr, out, version] {
      const std::uint64_t v =
          services::pull_snapshot(resolve(*addr, false).requests, *out, *version);
      std::cout << "wrote " << *out << " (policy version " << v << ")\n";
    });
  }
}

}  // namespace freefloat::app
