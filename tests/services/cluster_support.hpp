// Shared set-up of the multi-process service tests (cluster_test.cpp,
// resume_test.cpp): a tiny training config, child processes, endpoints and
// status polling on loopback.
#pragma once

#include "freefloat/client/client.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/services/cluster.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/curve.hpp"
#include "freefloat/transport/endpoints.hpp"

#include "../support/child_process.hpp"
#include "../support/tiny_run_config.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../actors/featherweight_model.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using freefloat::client::query_status;

namespace {

// Small and fast: 3-DOF fixed-base reach, tiny networks, tiny suites.
const std::string kTinyConfig = ::freefloat::testing_support::tiny_run_config(1500, 0.5);

class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    path_ = fs::temp_directory_path() /
            ("freefloat-services-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// A child `freefloat` process (its log appended to), killed if still running at the end.
class Process : public ::freefloat::testing_support::ChildProcess {
 public:
  Process(std::vector<std::string> args, const fs::path& log)
      : ChildProcess(std::move(args), log.string()) {}
};

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline fs::path write_config(const fs::path& dir) {
  const fs::path p = dir / "tiny.yaml";
  std::ofstream(p) << kTinyConfig;
  return p;
}

inline freefloat::services::LearnerEndpoints wait_for_endpoints(const fs::path& run_dir) {
  for (int i = 0; i < 600 && !fs::exists(run_dir / "endpoints.json"); ++i)
    std::this_thread::sleep_for(50ms);
  return freefloat::services::read_endpoints(run_dir.string());
}

inline std::vector<std::string> learner_args(const fs::path& config, const fs::path& run_dir) {
  return {"learner",
          "--config",
          config.string(),
          "--run-dir",
          run_dir.string(),
          "--ingest",
          "tcp://127.0.0.1:*",
          "--broadcast",
          "tcp://127.0.0.1:*",
          "--requests",
          "tcp://127.0.0.1:*",
          "--publish-every",
          "20"};
}

inline std::vector<std::string> actor_args(const freefloat::services::LearnerEndpoints& ep,
                                           int id) {
  return {"actor",
          "--ingest",
          ep.addresses.ingest,
          "--broadcast",
          ep.addresses.broadcast,
          "--requests",
          ep.addresses.requests,
          "--id",
          std::to_string(id),
          "--envs",
          "2",
          "--batch",
          "32"};
}

inline const freefloat::proto::ActorStatus* find_actor(const freefloat::proto::StatusReply& s,
                                                       std::uint32_t id) {
  for (const auto& a : s.actors())
    if (a.actor_id() == id) return &a;
  return nullptr;
}

// Polls status until `pred` holds or `timeout` passes.
template <class Pred>
freefloat::proto::StatusReply wait_status(const std::string& requests, Pred pred,
                                          std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  freefloat::proto::StatusReply s;
  while (std::chrono::steady_clock::now() < deadline) {
    s = query_status(requests);
    if (pred(s)) return s;
    std::this_thread::sleep_for(100ms);
  }
  return s;
}

}  // namespace

namespace {

// The newest checkpoint's counters (what a resume must continue from).
inline freefloat::training::CheckpointCounters newest_checkpoint(const fs::path& run,
                                                                 std::int64_t* updates) {
  const auto files = freefloat::training::list_checkpoints(run.string());
  if (files.empty()) return {};
  const auto c = freefloat::training::read_checkpoint(files.back());
  if (updates) *updates = c.learner.updates;
  return c.counters;
}

// An intact TransitionBatch frame of another run (its own run id and hash,
// 10 observations, 3 actions, 4 transitions): refused by any learner here.
inline std::string another_runs_batch() {
  const freefloat::proto::Header header = freefloat::transport::make_header("another-run", 1);
  freefloat::transport::TransitionBatchBuilder builder(header, 99, 10, 3, 4);
  const std::vector<float> o(10, 0.5f), act(3, 0.1f);
  for (int i = 0; i < 4; ++i) builder.add(o, act, 1.0f, o, false, false, 0.99f);
  std::string frame;
  builder.finish(frame);
  return frame;
}

inline std::string metrics_value_line(const fs::path& run) {
  std::string last;
  std::ifstream metrics(run / "metrics.jsonl");
  for (std::string line; std::getline(metrics, line);)
    if (line.find("freefloat_learner_env_steps_total") != std::string::npos) last = line;
  return last;
}

}  // namespace
