#include "freefloat/training/run_files.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/policy.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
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

std::uint64_t highest_policy_version(const std::filesystem::path& dir,
                                     const std::string& extension) {
  std::uint64_t best = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with("policy-") || !n.ends_with(extension)) continue;
    try {
      best =
          std::max<std::uint64_t>(best, std::stoull(n.substr(7, n.size() - 7 - extension.size())));
    } catch (const std::exception&) {
      // policy-<not a number>: not one of ours
    }
  }
  return best;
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
  snapshot.decision_interval = config.learner.decision_interval;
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

bool ranks_above(const evaluator::EvalSummary& a, const evaluator::EvalSummary& b) {
  if (a.success_rate != b.success_rate) return a.success_rate > b.success_rate;
  if (a.capture_avoid_rate != b.capture_avoid_rate)
    return a.capture_avoid_rate > b.capture_avoid_rate;
  return a.final_d_mean < b.final_d_mean;
}

namespace {
fs::path best_record_path(const std::string& run_dir) { return fs::path(run_dir) / "best.json"; }
}  // namespace

std::optional<BestRecord> read_best_record(const std::string& run_dir) {
  const fs::path path = best_record_path(run_dir);
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  try {
    const auto j = nlohmann::json::parse(common::read_file(path.string()));
    BestRecord r;
    r.policy_version = j.at("policy_version").get<std::uint64_t>();
    r.env_steps = j.at("env_steps").get<std::uint64_t>();
    r.eval.episodes = j.at("episodes").get<int>();
    r.eval.success_rate = j.at("success_rate").get<double>();
    r.eval.capture_avoid_rate = j.at("capture_avoid_rate").get<double>();
    r.eval.final_d_mean = j.at("final_d_mean").get<double>();
    return r;
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + " is unreadable (" + e.what() + ")");
  }
}

std::string describe_best(const std::string& run_dir) {
  try {
    const auto best = read_best_record(run_dir);
    if (!best) return "none (no evaluation yet)";
    char figures[128];
    std::snprintf(figures, sizeof figures, "success %.1f %% of %d episodes",
                  100.0 * best->eval.success_rate, best->eval.episodes);
    return (fs::path(run_dir) / "snapshots" / "best").string() + " (version " +
           std::to_string(best->policy_version) + " at " + std::to_string(best->env_steps) +
           " env steps: " + figures + ")";
  } catch (const std::runtime_error& e) {
    return std::string("unknown: ") + e.what();
  }
}

BestUpdate update_best_snapshot(const std::string& run_dir, const policy::PolicySnapshot& snapshot,
                                const evaluator::EvalSummary& eval) {
  BestUpdate update;
  try {
    if (const auto best = read_best_record(run_dir)) {
      update.best_version = best->policy_version;
      if (!ranks_above(eval, best->eval)) return update;
    }
  } catch (const std::runtime_error& e) {
    update.replaced_invalid = e.what();
  }
  common::write_file_atomically((fs::path(run_dir) / "snapshots" / "best").string(),
                                policy::serialize_snapshot(snapshot));
  const nlohmann::json j = {{"policy_version", snapshot.metadata.policy_version},
                            {"env_steps", snapshot.metadata.env_steps},
                            {"episodes", eval.episodes},
                            {"success_rate", eval.success_rate},
                            {"capture_avoid_rate", eval.capture_avoid_rate},
                            {"final_d_mean", eval.final_d_mean}};
  common::write_file_atomically(best_record_path(run_dir).string(), j.dump(2) + "\n");
  update.is_best = true;
  update.best_version = snapshot.metadata.policy_version;
  return update;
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
  ++pending_;
}

bool EpisodeLog::flush() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  if (!ok) {
    records_lost_ += pending_;
    out_.clear();
  }
  pending_ = 0;
  return ok;
}

std::string evaluation_jsonl(std::uint64_t version, std::int64_t env_steps, std::int64_t updates,
                             double wall_seconds, const evaluator::EvalSummary& eval) {
  const nlohmann::json line = {
      {"event", "evaluation"},  {"policy_version", version},
      {"env_steps", env_steps}, {"updates", updates},
      {"wall_s", wall_seconds}, {"eval", nlohmann::json::parse(evaluator::to_json(eval))}};
  return line.dump();
}

std::optional<std::int64_t> first_successful_evaluation(const std::string& run_dir) {
  std::ifstream in(fs::path(run_dir) / "metrics.jsonl");
  std::string text;
  while (std::getline(in, text)) {
    const nlohmann::json line = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (!line.is_object() || line.value("event", std::string()) != "evaluation") continue;
    const auto eval = line.find("eval");
    const auto steps = line.find("env_steps");
    if (eval == line.end() || !eval->is_object() || steps == line.end() ||
        !steps->is_number_integer())
      continue;
    const auto rate = eval->find("success_rate");
    if (rate != eval->end() && rate->is_number() && rate->get<double>() > 0.0)
      return steps->get<std::int64_t>();
  }
  return std::nullopt;
}

}  // namespace freefloat::training
