#include "freefloat/services/local_cluster.hpp"

#include "freefloat/client/client.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/child_process.hpp"
#include "freefloat/common/progress.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

namespace freefloat::services {

using client::query_status;

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// A service process of the cluster, by name for its log lines.
struct Service {
  std::string name;
  common::ChildProcess process;
};

Service start_service(const std::string& binary, const std::string& name,
                      std::vector<std::string> args, const std::string& log_path) {
  args.insert(args.begin(), binary);
  try {
    return {name, common::ChildProcess(std::move(args), common::log_to(log_path))};
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("cannot start the " + name + " process: " + e.what());
  }
}

// Waits for the learner to bind its sockets (it then writes endpoints.json).
LearnerEndpoints await_learner(Service& learner, const fs::path& root,
                               const std::function<bool()>& stopping) {
  const auto wait_start = Clock::now();
  while (!fs::exists(root / "endpoints.json")) {
    if (const auto status = learner.process.exit_status()) {
      throw std::runtime_error("the learner exited during start-up (" +
                               common::describe_exit_status(*status) + "); see " +
                               learner.process.log_path());
    }
    if (stopping() || Clock::now() - wait_start > std::chrono::seconds(60)) {
      learner.process.stop(std::chrono::seconds(10));
      throw std::runtime_error("the learner did not start within 60 s; see " +
                               learner.process.log_path());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return read_endpoints(root.string());
}

std::vector<Service> start_actors(const std::string& binary, const LearnerEndpoints& ep, int count,
                                  int envs,
                                  const std::function<std::string(const std::string&)>& logfile) {
  std::vector<Service> actors;
  for (int i = 0; i < count; ++i) {
    const std::string name = "actor-" + std::to_string(i);
    actors.push_back(start_service(
        binary, name,
        {"actor", "--ingest", ep.addresses.ingest, "--broadcast", ep.addresses.broadcast,
         "--requests", ep.addresses.requests, "--id", std::to_string(i), "--envs",
         std::to_string(envs), "--fleet-size", std::to_string(count)},
        logfile(name)));
  }
  return actors;
}

// The one-line progress of `train` on the local cluster: redrawn in place on
// a terminal, a line per poll otherwise; rates need two polls (a resumed run
// starts at its totals).
class ProgressLine {
 public:
  ProgressLine(std::ostream& out, bool redraw, std::int64_t max_env_steps, double max_minutes)
      : out_(out), redraw_(redraw), max_env_steps_(max_env_steps), max_minutes_(max_minutes) {}

  void show(const proto::StatusReply& s, LocalClusterSummary& summary) {
    const auto now = Clock::now();
    const double dt = have_previous_ ? std::chrono::duration<double>(now - last_t_).count() : 0.0;
    const auto steps = static_cast<std::int64_t>(s.env_steps());
    const auto updates = static_cast<std::int64_t>(s.updates());
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double step_rate = dt > 0 ? (steps - last_steps_) / dt : 0.0;
    std::ostringstream line;
    line << std::fixed << std::setprecision(0) << "[train] " << elapsed << " s  env steps "
         << steps;
    if (max_env_steps_ > 0) line << "/" << max_env_steps_;
    line << "  updates " << updates << "  episodes " << s.episodes() << "  success(last 100) "
         << std::setprecision(1) << 100.0 * s.recent_success_rate() << " %";
    if (s.eval_policy_version() > 0) {
      line << "  eval " << std::setprecision(0) << 100.0 * s.eval_success_rate() << " % (v"
           << s.eval_policy_version() << ")";
    }
    line << "  " << std::setprecision(0) << step_rate << " steps/s  "
         << (dt > 0 ? (updates - last_updates_) / dt : 0.0) << " updates/s  weights v"
         << s.weights_version() << "  actors " << s.actors_size() << "  learner busy "
         << std::setprecision(0) << 100.0 * s.update_busy_ratio() << " %";
    if (const double eta =
            common::remaining_seconds(steps, max_env_steps_, step_rate, elapsed, max_minutes_);
        eta >= 0) {
      line << "  ETA " << common::format_duration(eta);
    }
    if (redraw_) {
      out_ << "\r\33[2K" << line.str() << std::flush;  // clear the line, redraw
      open_ = true;
    } else {
      out_ << line.str() << "\n" << std::flush;
    }
    last_steps_ = steps;
    last_updates_ = updates;
    last_t_ = now;
    have_previous_ = true;
    summary.env_steps = steps;
    summary.updates = updates;
    summary.weights_version = s.weights_version();
  }
  // Ends an in-place line before any other output.
  void end_line() {
    if (open_) out_ << "\n";
    open_ = false;
  }

 private:
  std::ostream& out_;
  const bool redraw_;
  const std::int64_t max_env_steps_;
  const double max_minutes_;
  const Clock::time_point start_ = Clock::now();
  Clock::time_point last_t_ = start_;
  std::int64_t last_steps_ = 0, last_updates_ = 0;
  bool have_previous_ = false;
  bool open_ = false;
};

// The learner's own final counts (RUN_DIR/summary.json) into `summary`.
void read_learner_summary(const fs::path& root, LocalClusterSummary& summary, std::ostream& out) {
  try {
    const auto j = nlohmann::json::parse(common::read_file((root / "summary.json").string()));
    summary.env_steps = j.at("env_steps").get<std::int64_t>();
    summary.updates = j.at("updates").get<std::int64_t>();
    summary.episodes = j.at("episodes").get<std::int64_t>();
    summary.episodes_diverged = j.value("episodes_diverged", std::int64_t{0});
    summary.weights_version = j.at("final_policy_version").get<std::uint64_t>();
    summary.from_learner_summary = true;
  } catch (const std::exception& e) {
    out << "[train] could not read the learner's summary.json (" << e.what()
        << "); the counts below are from its last status reply\n";
  }
}

// The learner's command line: any free loopback ports, a fresh config or
// --resume, and the budgets the user gave.
std::vector<std::string> learner_arguments(const LocalClusterOptions& o,
                                           const std::string& config_file) {
  std::vector<std::string> learner_args = {
      "learner",     "--run-dir",         o.run_dir,    "--ingest",         "tcp://127.0.0.1:*",
      "--broadcast", "tcp://127.0.0.1:*", "--requests", "tcp://127.0.0.1:*"};
  if (o.resume) {
    learner_args.push_back("--resume");  // the run's own config.yaml
  } else {
    learner_args.insert(learner_args.end(), {"--config", config_file});
  }
  if (o.max_env_steps)
    learner_args.insert(learner_args.end(), {"--max-env-steps", std::to_string(*o.max_env_steps)});
  if (o.max_minutes) {
    std::ostringstream m;
    m << std::setprecision(17) << *o.max_minutes;
    learner_args.insert(learner_args.end(), {"--max-minutes", m.str()});
  }
  return learner_args;
}

// A learner that fails before its budget ends (a signal, a failing exit) is
// started again from its newest checkpoint at most this often, as compose's
// `restart: on-failure:3`: libzmq 4.3.4 can abort a process
// (docs/operations.md, "Known limitations"). It binds its old ports again,
// so the actors and the evaluator reconnect on their own.
constexpr int kLearnerRestarts = 3;

// Whether the exited learner is to be resumed; says so, or why not.
bool restart_learner(Service& learner, LocalClusterSummary& summary, const std::string& run_dir,
                     std::ostream& out) {
  const int status = learner.process.exit_status().value_or(0);
  if (status == 0) return false;  // its budget ended: it wrote its final snapshot
  out << "[train] the learner exited (" << common::describe_exit_status(status) << "); see "
      << learner.process.log_path() << "\n";
  if (summary.learner_restarts >= kLearnerRestarts) {
    out << "[train] not restarting it: it failed " << kLearnerRestarts + 1 << " times\n";
    return false;
  }
  if (training::list_checkpoints(run_dir).empty()) {
    out << "[train] not restarting it: the run has no checkpoint yet\n";
    return false;
  }
  ++summary.learner_restarts;
  out << "[train] restarting the learner from its newest checkpoint (" << summary.learner_restarts
      << " of at most " << kLearnerRestarts << ")\n"
      << std::flush;
  return true;
}

}  // namespace

LocalClusterSummary run_local_cluster(const LocalClusterOptions& o) {
  std::ostream& out = o.progress ? *o.progress : std::cerr;
  if (o.actors < 1) throw std::invalid_argument("--actors must be >= 1");
  const training::TrainConfig& config = o.config;
  const fs::path root(o.run_dir);
  training::prepare_run_dir(config, o.run_dir);
  std::error_code ec;
  fs::create_directories(root / "logs", ec);
  fs::remove(root / "endpoints.json", ec);
  const std::string config_file = (root / "config.yaml").string();
  const int envs =
      o.envs_per_actor > 0 ? o.envs_per_actor : std::max(1, config.collector.envs / o.actors);
  const auto stopping = [&] { return o.stop && o.stop->load(); };
  const auto logfile = [&](const std::string& n) {
    return (root / "logs" / (n + ".log")).string();
  };
  const std::int64_t max_env_steps = o.max_env_steps.value_or(config.max_env_steps);

  const std::vector<std::string> learner_args = learner_arguments(o, config_file);
  Service learner = start_service(o.binary, "learner", learner_args, logfile("learner"));
  const LearnerEndpoints ep = await_learner(learner, root, stopping);
  std::vector<Service> actors = start_actors(o.binary, ep, o.actors, envs, logfile);
  Service evaluator =
      start_service(o.binary, "evaluator", {"evaluator", "--requests", ep.addresses.requests},
                    logfile("evaluator"));
  out << "[train] local cluster in " << o.run_dir << ": learner (pid " << learner.process.pid()
      << "), " << o.actors << " actors x " << envs << " envs, evaluator; metrics " << ep.metrics_url
      << "; logs in " << (root / "logs").string() << "\n"
      << std::flush;

  LocalClusterSummary summary;
  ProgressLine progress(out, o.redraw_progress, max_env_steps,
                        // a resumed run's minutes count its past too
                        o.resume ? 0.0 : o.max_minutes.value_or(config.max_minutes));
  auto last_report = Clock::now() - std::chrono::hours(1);
  LocalClusterOptions resumed = o;
  resumed.resume = true;
  while (true) {
    if (!learner.process.running()) {
      progress.end_line();
      if (stopping() || !restart_learner(learner, summary, o.run_dir, out)) break;
      learner = start_service(o.binary, "learner", learner_arguments(resumed, config_file),
                              logfile("learner"));
      continue;
    }
    if (stopping()) {
      summary.stopped_early = true;
      break;
    }
    for (auto& a : actors) {
      if (a.process.pid() > 0 && !a.process.running()) {
        progress.end_line();
        out << "[train] " << a.name << " exited ("
            << common::describe_exit_status(a.process.exit_status().value_or(-1)) << "); see "
            << a.process.log_path() << "\n";
      }
    }
    if (Clock::now() - last_report >= std::chrono::duration<double>(config.report_seconds)) {
      last_report = Clock::now();
      try {
        progress.show(query_status(ep.addresses.requests, std::chrono::milliseconds(500)), summary);
      } catch (const std::exception&) {
        // The learner may be busy writing its final snapshot; the next poll tells.
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  progress.end_line();
  // Learner first: it writes the final snapshot and answers the evaluator
  // until that snapshot is scored (at most 600 s); then the actors and the
  // evaluator.
  learner.process.stop(std::chrono::seconds(660));
  for (auto& a : actors) a.process.stop(std::chrono::seconds(10));
  evaluator.process.stop(std::chrono::seconds(600));

  // The final counts are the learner's own (summary.json), not the last poll.
  read_learner_summary(root, summary, out);
  for (const auto& entry : fs::directory_iterator(root / "eval", ec)) {
    (void)entry;
    ++summary.evaluations;
  }
  out << "[train] done; newest snapshot: " << (root / "snapshots" / "latest").string()
      << "\n[train] best snapshot: " << training::describe_best(root.string())
      << "\n[train] evaluations: " << (root / "eval").string() << " (" << summary.evaluations
      << ")\n[train] metrics: " << (root / "metrics.jsonl").string()
      << "\n[train] summary: " << (root / "summary.json").string() << "\n"
      << std::flush;
  return summary;
}

}  // namespace freefloat::services

namespace freefloat::services {

ClusterRate measure_cluster(const LocalClusterOptions& o, double warmup_seconds, double seconds,
                            bool learn) {
  if (o.actors < 1) throw std::invalid_argument("bench cluster: actors must be >= 1");
  if (!(seconds > 0) || warmup_seconds < 0)
    throw std::invalid_argument("bench cluster: need seconds > 0 and warm-up >= 0");
  training::TrainConfig config = o.config;
  config.max_env_steps = 0;
  config.max_minutes = 0;
  config.evaluation.every_env_steps = 0;
  config.checkpoint.every_seconds = 0;
  // Far beyond any run: the learner only ingests (see the header).
  if (!learn) config.learning_starts = std::int64_t{1} << 50;
  const fs::path root(o.run_dir);
  training::prepare_run_dir(config, o.run_dir);
  std::error_code ec;
  fs::create_directories(root / "logs", ec);
  fs::remove(root / "endpoints.json", ec);
  const int envs =
      o.envs_per_actor > 0 ? o.envs_per_actor : std::max(1, config.collector.envs / o.actors);
  const auto logfile = [&](const std::string& n) {
    return (root / "logs" / (n + ".log")).string();
  };
  Service learner = start_service(
      o.binary, "learner",
      {"learner", "--config", (root / "config.yaml").string(), "--run-dir", o.run_dir, "--ingest",
       "tcp://127.0.0.1:*", "--broadcast", "tcp://127.0.0.1:*", "--requests", "tcp://127.0.0.1:*"},
      logfile("learner"));
  const LearnerEndpoints ep = await_learner(learner, root, [] { return false; });
  std::vector<Service> actors = start_actors(o.binary, ep, o.actors, envs, logfile);
  const auto stop_all = [&] {
    for (auto& a : actors) a.process.stop(std::chrono::seconds(10));
    learner.process.stop(std::chrono::seconds(30));
  };
  {
    // Warm-up: every actor has joined and sent, then the clocks settle.
    const auto joined_by = Clock::now() + std::chrono::seconds(60);
    while (query_status(ep.addresses.requests).actors_size() < o.actors) {
      if (Clock::now() > joined_by)
        throw std::runtime_error("bench cluster: not every actor sent data within 60 s; see " +
                                 (root / "logs").string());
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(warmup_seconds));
    const proto::StatusReply a = query_status(ep.addresses.requests);
    const auto ta = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const proto::StatusReply b = query_status(ep.addresses.requests);
    const double dt = std::chrono::duration<double>(Clock::now() - ta).count();
    stop_all();
    ClusterRate r;
    r.actors = o.actors;
    r.envs_per_actor = envs;
    r.seconds = dt;
    r.env_steps = static_cast<std::int64_t>(b.env_steps() - a.env_steps());
    r.env_steps_per_s = static_cast<double>(r.env_steps) / dt;
    r.updates_per_s = static_cast<double>(b.updates() - a.updates()) / dt;
    return r;
  }
}

}  // namespace freefloat::services
