#include "freefloat/training/run_files.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/policy.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace freefloat::training {

learner::ReplayOptions replay_options(const learner::LearnerOptions& l) {
  learner::ReplayOptions r;
  r.capacity = l.replay_capacity;
  r.prioritized = l.prioritized_replay;
  r.alpha = l.per_alpha;
  r.beta = l.per_beta_start;
  r.priority_epsilon = l.per_epsilon;
  return r;
}

namespace fs = std::filesystem;

void prepare_run_dir(const TrainConfig& config, const std::string& run_dir) {
  const fs::path root(run_dir);
  std::error_code ec;
  fs::create_directories(root / "snapshots", ec);
  if (!ec) fs::create_directories(root / "eval", ec);
  if (ec)
    throw std::runtime_error("cannot create run directory '" + run_dir + "': " + ec.message());
  common::write_file_atomically((root / "config.yaml").string(), to_yaml(config));
}

std::string run_id_of(const std::string& run_dir) {
  fs::path p(run_dir);
  if (!p.has_filename()) p = p.parent_path();  // "runs/r1/"
  return p.filename().string();
}

std::vector<int> rate_feedback_indices(const learner::LearnerOptions& options,
                                       const envs::ObservationLayout& layout) {
  std::vector<int> indices;
  for (std::size_t k = 0; k < options.joint_rate_feedback.size(); ++k) {
    const std::string name = "dq" + std::to_string(k + 1);
    try {
      indices.push_back(layout.index(name));
    } catch (const std::out_of_range&) {
      throw std::invalid_argument(
          "learner.joint_rate_feedback has " + std::to_string(options.joint_rate_feedback.size()) +
          " gains but the observation has no joint rate '" + name + "' (one gain per joint)");
    }
  }
  return indices;
}

policy::PolicySnapshot build_snapshot(const learner::Ddpg& ddpg,
                                      const envs::ModelDescription& model,
                                      const envs::ObservationLayout& layout,
                                      const TrainConfig& config, const SnapshotInfo& info) {
  policy::PolicySnapshot snapshot;
  snapshot.network = ddpg.export_actor();
  snapshot.normalizer = ddpg.export_normalizer();
  snapshot.torque_limits = model.torque_limits().cast<float>();
  snapshot.rate_feedback = ddpg.rate_feedback();
  auto& meta = snapshot.metadata;
  meta.model_name = model.name;
  // A snapshot records which description it was trained on (style.md, MuJoCo):
  // the name and where it came from; built-ins are versioned with the binary.
  // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "lit" + string&&.
  meta.model_description = "model: ";
  meta.model_description.append(model.name).append("\nsource: ").append(model.source).append("\n");
  meta.scenario_name = config.scenario.name;
  meta.observation_names = layout.names();
  for (int k = 0; k < ddpg.act_dim(); ++k)
    meta.action_names.push_back(std::string("u").append(std::to_string(k + 1)));
  meta.policy_version = info.version;
  meta.training_step = static_cast<std::uint64_t>(ddpg.updates());
  meta.env_steps = info.env_steps;
  meta.config_hash = config_hash(config);
  meta.run_id = info.run_id;
  meta.created_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  return snapshot;
}

std::string write_snapshot(const std::string& run_dir, const policy::PolicySnapshot& snapshot) {
  const fs::path dir = fs::path(run_dir) / "snapshots";
  const std::string path =
      (dir / ("policy-" + std::to_string(snapshot.metadata.policy_version) + ".pb")).string();
  const std::string bytes = policy::serialize_snapshot(snapshot);
  common::write_file_atomically(path, bytes);
  // Written after the versioned file: whoever sees `latest` change can also
  // find policy-<N>.pb.
  common::write_file_atomically((dir / "latest").string(), bytes);
  return path;
}

evaluator::EvalSummary evaluate_snapshot(const policy::PolicySnapshot& snapshot,
                                         const TrainConfig& config) {
  evaluator::SuiteOptions suite;
  suite.episodes = config.evaluation.episodes;
  suite.seed = config.evaluation.seed;
  const policy::Policy policy(snapshot);
  return evaluator::evaluate(policy, config.scenario, suite);
}

void write_evaluation(const std::string& run_dir, std::uint64_t version,
                      const evaluator::EvalSummary& eval) {
  common::write_file_atomically(
      (fs::path(run_dir) / "eval" / ("policy-" + std::to_string(version) + ".json")).string(),
      evaluator::to_json(eval, true) + "\n");
}

EpisodeLog::EpisodeLog(const std::string& run_dir)
    : path_((fs::path(run_dir) / "episodes.jsonl").string()), out_(path_, std::ios::app) {
  if (!out_) throw std::runtime_error("cannot open " + path_ + " for appending");
}

void EpisodeLog::append(const EpisodeRecord& r) {
  // JSON has no NaN/Inf: write null for a non-finite value.
  const auto num = [](char* buf, std::size_t n, double v) {
    if (std::isfinite(v))
      std::snprintf(buf, n, "%.9g", v);
    else
      std::snprintf(buf, n, "null");
  };
  char ret[32], wall[32], d[32], th[32], line[384];
  num(ret, sizeof ret, r.episode_return);
  num(wall, sizeof wall, r.wall_seconds);
  num(d, sizeof d, r.min_d);
  num(th, sizeof th, r.min_theta_deg);
  const int n = std::snprintf(
      line, sizeof line,
      "{\"env_steps\":%lld,\"actor\":%u,\"return\":%s,\"length\":%d,\"success\":%s,"
      "\"capture_avoid\":%s,\"wall_seconds\":%s,\"min_d\":%s,\"min_theta_deg\":%s,"
      "\"diverged\":%s}\n",
      static_cast<long long>(r.env_steps), r.actor, ret, r.length, r.success ? "true" : "false",
      r.capture_avoid ? "true" : "false", wall, d, th, r.diverged ? "true" : "false");
  if (n > 0) out_.write(line, std::min<std::streamsize>(n, sizeof line - 1));
}

void EpisodeLog::flush() { out_.flush(); }

std::string evaluation_jsonl(std::uint64_t version, std::int64_t env_steps, std::int64_t updates,
                             double wall_seconds, const evaluator::EvalSummary& eval) {
  const nlohmann::json line = {
      {"event", "evaluation"},  {"policy_version", version},
      {"env_steps", env_steps}, {"updates", updates},
      {"wall_s", wall_seconds}, {"eval", nlohmann::json::parse(evaluator::to_json(eval))}};
  return line.dump();
}

}  // namespace freefloat::training
