// A small run directory for the report tests: config.yaml, a random-policy
// snapshot, metrics.jsonl and episodes.jsonl (the cluster's format, with a few
// broken lines on purpose).
#pragma once

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/training/train_config.hpp"

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>

namespace freefloat::report::fixture {

namespace fs = std::filesystem;

class RunFixture {
 public:
  // A run of `scenario` with `episodes` episodes in episodes.jsonl (every 4th a success).
  RunFixture(const std::string& name, const std::string& scenario, int episodes = 40,
             int episode_steps = 40)
      : dir_(fs::temp_directory_path() /
             ("freefloat-report-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "snapshots");
    fs::create_directories(dir_ / "eval");
    const std::string yaml = "scenario: " + scenario + "\nscenario_overrides:\n  episode_steps: " +
                             std::to_string(episode_steps) +
                             "\nevaluation: {episodes: 4, seed: 7}\n";
    config_ = training::parse_train_config(yaml, "fixture");
    common::write_file_atomically((dir_ / "config.yaml").string(), training::to_yaml(config_));
    const envs::Env probe(config_.scenario);
    policy::RandomPolicyOptions options;
    options.observation_size = probe.observation_size();
    options.action_size = probe.action_size();
    options.hidden = {16};
    policy::PolicySnapshot snap = policy::make_random_snapshot(options);
    snap.metadata.policy_version = 3;
    snap.metadata.env_steps = 12000;
    snap.metadata.scenario_name = scenario;
    snap.metadata.run_id = "fixture";
    snapshot_ = snap;
    policy::save_snapshot(snap, (dir_ / "snapshots" / "latest").string());
    std::ofstream metrics(dir_ / "metrics.jsonl");
    for (int i = 1; i <= 3; ++i) {
      metrics << R"({"event":"progress","env_steps":)" << 4000 * i << R"(,"train_success_rate":0.)"
              << i << R"(,"train_return_mean":-)" << 10 * i << "}\n";
      metrics << R"({"event":"evaluation","policy_version":)" << i << R"(,"env_steps":)" << 4000 * i
              << R"(,"eval":{"success_rate":0.)" << i
              << R"(,"capture_avoid_rate":0.1,"min_d_mean":0.3,"min_theta_deg_mean":20}})"
              << "\n";
    }
    metrics << "{\"event\":\"progress\",\"env_st\n";  // torn last line
    if (episodes > 0) {
      std::ofstream ep(dir_ / "episodes.jsonl");
      for (int i = 0; i < episodes; ++i) {
        ep << R"({"env_steps":)" << 400 * (i + 1) << R"(,"actor":)" << i % 2 << R"(,"return":)"
           << -100 + i << R"(,"length":400,"success":)" << (i % 4 == 0 ? "true" : "false")
           << R"(,"capture_avoid":false,"wall_seconds":1.5})"
           << "\n";
      }
      ep << "not json at all\n";
      ep << R"({"env_steps":1,"return":"high","success":true})"
         << "\n";
    }
  }
  ~RunFixture() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  RunFixture(const RunFixture&) = delete;
  RunFixture& operator=(const RunFixture&) = delete;

  std::string dir() const { return dir_.string(); }
  fs::path path() const { return dir_; }
  const training::TrainConfig& config() const { return config_; }
  const policy::PolicySnapshot& snapshot() const { return snapshot_; }

 private:
  fs::path dir_;
  training::TrainConfig config_;
  policy::PolicySnapshot snapshot_;
};

}  // namespace freefloat::report::fixture
