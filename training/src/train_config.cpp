#include "freefloat/training/train_config.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/sealed_envelope.hpp"

#include <yaml-cpp/yaml.h>

namespace freefloat::training {

using common::ConfigMap;
using common::Range;

void resolve_scenario(TrainConfig& config) {
  config.scenario = envs::load_scenario(config.scenario_name);
  if (!config.scenario_overrides_yaml.empty()) {
    envs::apply_scenario_overrides(
        config.scenario, config.scenario_overrides_yaml,
        config.source.empty() ? "scenario_overrides" : config.source + ": scenario_overrides");
  }
  // The collector's discount for n-step sums is the learner's (spec §6 γ).
  config.collector.gamma = config.learner.gamma;
  config.collector.n_step = config.learner.n_step;
  config.collector.noise = config.learner.noise;
  config.collector.noise_sigma = config.learner.noise_sigma;
  config.collector.noise_scale = config.learner.action_noise_scale;
  config.collector.ou_theta = config.learner.ou_theta;
  config.collector.ou_dt = config.learner.ou_dt;
  config.collector.decision_interval = config.learner.decision_interval;
  config.collector.held_rate_feedback = config.learner.joint_rate_feedback;
  config.collector.seed = config.seed;
  config.learner.seed = common::derive_seed(config.seed, 0x6C6561726EULL);  // "learn"
}

TrainConfig default_train_config(const std::string& scenario) {
  TrainConfig config;
  config.scenario_name = scenario;
  config.collector.random_steps = 5000;
  resolve_scenario(config);
  return config;
}

TrainConfig parse_train_config(const std::string& yaml_text, const std::string& source) {
  const ConfigMap map = ConfigMap::parse(yaml_text, source);
  TrainConfig c;
  c.source = source;
  c.scenario_name = map.string("scenario", c.scenario_name);
  c.scenario_overrides_yaml = map.yaml_text("scenario_overrides");
  c.seed = static_cast<std::uint64_t>(map.integer("seed", 0, Range::at_least(0)));
  c.max_env_steps = map.integer("max_env_steps", c.max_env_steps, Range::at_least(0));
  c.max_minutes = map.number("max_minutes", c.max_minutes, Range::at_least(0));
  c.updates_per_env_step = map.number("updates_per_env_step", c.updates_per_env_step, {0.0, 64.0});
  c.learning_starts = map.integer("learning_starts", c.learning_starts, Range::at_least(1));
  c.report_seconds = map.number("report_seconds", c.report_seconds, {0.1, 3600.0});
  c.collector.envs = static_cast<int>(map.integer("envs", c.collector.envs, {1, 4096}));
  c.collector.threads = static_cast<int>(map.integer("env_threads", c.collector.threads, {1, 256}));
  c.collector.random_steps = map.integer("random_steps", 5000, Range::at_least(0));
  c.collector.hindsight_goals =
      static_cast<int>(map.integer("hindsight_goals", c.collector.hindsight_goals, {0, 64}));
  c.learner = learner::load_learner_options(map.child_or_empty("learner"));
  const ConfigMap eval = map.child_or_empty("evaluation");
  c.evaluation.every_env_steps =
      eval.integer("every_env_steps", c.evaluation.every_env_steps, Range::at_least(0));
  c.evaluation.episodes =
      static_cast<int>(eval.integer("episodes", c.evaluation.episodes, {1, 100000}));
  c.evaluation.seed = static_cast<std::uint64_t>(eval.integer("seed", 1000, Range::at_least(0)));
  eval.finish();
  const ConfigMap ckpt = map.child_or_empty("checkpoint");
  c.checkpoint.every_seconds =
      ckpt.number("every_seconds", c.checkpoint.every_seconds, {0.0, 86400.0});
  c.checkpoint.replay = ckpt.boolean("replay", c.checkpoint.replay);
  c.checkpoint.keep = static_cast<int>(ckpt.integer("keep", c.checkpoint.keep, {1, 1000}));
  ckpt.finish();
  const ConfigMap snaps = map.child_or_empty("snapshots");
  c.snapshots.keep_last =
      static_cast<int>(snaps.integer("keep_last", c.snapshots.keep_last, {0, 1000000}));
  c.snapshots.keep_every =
      static_cast<int>(snaps.integer("keep_every", c.snapshots.keep_every, {0, 1000000}));
  snaps.finish();
  map.finish();
  if (c.learner.decision_interval > 1 && c.collector.hindsight_goals > 0) {
    map.fail("hindsight_goals",
             "relabels single control steps; it needs learner.decision_interval 1 (got " +
                 std::to_string(c.learner.decision_interval) + ")");
  }
  if (c.learning_starts < c.learner.batch_size) {
    map.fail("learning_starts",
             "must be at least learner.batch_size (" + std::to_string(c.learner.batch_size) + ")");
  }
  resolve_scenario(c);
  return c;
}

TrainConfig load_train_config(const std::string& path) {
  std::string text;
  try {
    text = common::read_file(path);
  } catch (const std::exception& e) {
    throw common::ConfigError(std::string("training config: ") + e.what());
  }
  return parse_train_config(text, path);
}

namespace {

const char* algorithm_name(learner::Algorithm a) {
  return a == learner::Algorithm::kTd3 ? "td3" : "ddpg";
}
const char* noise_name(learner::NoiseKind k) {
  return k == learner::NoiseKind::kOrnsteinUhlenbeck ? "ou" : "gaussian";
}

}  // namespace

std::string to_yaml(const TrainConfig& c) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "scenario" << YAML::Value << c.scenario_name;
  if (!c.scenario_overrides_yaml.empty()) {
    out << YAML::Key << "scenario_overrides" << YAML::Value
        << YAML::Load(c.scenario_overrides_yaml);
  }
  out << YAML::Key << "seed" << YAML::Value << c.seed;
  out << YAML::Key << "max_env_steps" << YAML::Value << c.max_env_steps;
  out << YAML::Key << "max_minutes" << YAML::Value << c.max_minutes;
  out << YAML::Key << "updates_per_env_step" << YAML::Value << c.updates_per_env_step;
  out << YAML::Key << "learning_starts" << YAML::Value << c.learning_starts;
  out << YAML::Key << "report_seconds" << YAML::Value << c.report_seconds;
  out << YAML::Key << "envs" << YAML::Value << c.collector.envs;
  out << YAML::Key << "env_threads" << YAML::Value << c.collector.threads;
  out << YAML::Key << "random_steps" << YAML::Value << c.collector.random_steps;
  out << YAML::Key << "hindsight_goals" << YAML::Value << c.collector.hindsight_goals;
  const auto& l = c.learner;
  out << YAML::Key << "learner" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "hidden" << YAML::Value << YAML::Flow << l.hidden;
  out << YAML::Key << "algorithm" << YAML::Value << algorithm_name(l.algorithm);
  out << YAML::Key << "gamma" << YAML::Value << l.gamma;
  out << YAML::Key << "tau" << YAML::Value << l.tau;
  out << YAML::Key << "actor_lr" << YAML::Value << l.actor_lr;
  out << YAML::Key << "critic_lr" << YAML::Value << l.critic_lr;
  out << YAML::Key << "adam_beta1" << YAML::Value << l.adam_beta1;
  out << YAML::Key << "adam_beta2" << YAML::Value << l.adam_beta2;
  out << YAML::Key << "adam_epsilon" << YAML::Value << l.adam_epsilon;
  out << YAML::Key << "grad_clip_norm" << YAML::Value << l.grad_clip_norm;
  out << YAML::Key << "actor_action_l2" << YAML::Value << l.actor_action_l2;
  if (l.policy_average_tau > 0) {  // written only when set: older runs keep their hash
    out << YAML::Key << "policy_average_tau" << YAML::Value << l.policy_average_tau;
  }
  out << YAML::Key << "final_layer_init" << YAML::Value << l.final_layer_init;
  out << YAML::Key << "batch_size" << YAML::Value << l.batch_size;
  out << YAML::Key << "replay_capacity" << YAML::Value << l.replay_capacity;
  out << YAML::Key << "prioritized_replay" << YAML::Value << l.prioritized_replay;
  out << YAML::Key << "per_alpha" << YAML::Value << l.per_alpha;
  out << YAML::Key << "per_beta_start" << YAML::Value << l.per_beta_start;
  out << YAML::Key << "per_beta_updates" << YAML::Value << l.per_beta_updates;
  out << YAML::Key << "per_epsilon" << YAML::Value << l.per_epsilon;
  out << YAML::Key << "n_step" << YAML::Value << l.n_step;
  out << YAML::Key << "td3_policy_delay" << YAML::Value << l.td3_policy_delay;
  out << YAML::Key << "td3_target_noise" << YAML::Value << l.td3_target_noise;
  out << YAML::Key << "td3_noise_clip" << YAML::Value << l.td3_noise_clip;
  out << YAML::Key << "noise" << YAML::Value << noise_name(l.noise);
  out << YAML::Key << "noise_sigma" << YAML::Value << l.noise_sigma;
  out << YAML::Key << "ou_theta" << YAML::Value << l.ou_theta;
  out << YAML::Key << "ou_dt" << YAML::Value << l.ou_dt;
  if (!l.action_noise_scale.empty()) {  // written only when set: older runs keep their hash
    out << YAML::Key << "action_noise_scale" << YAML::Value << YAML::Flow << l.action_noise_scale;
  }
  if (!l.actor_output_step_scale.empty()) {
    out << YAML::Key << "actor_output_step_scale" << YAML::Value << YAML::Flow
        << l.actor_output_step_scale;
  }
  if (!l.joint_rate_feedback.empty()) {
    out << YAML::Key << "joint_rate_feedback" << YAML::Value << YAML::Flow << l.joint_rate_feedback;
  }
  if (l.decision_interval != 1)  // written only when set: older runs keep their hash
    out << YAML::Key << "decision_interval" << YAML::Value << l.decision_interval;
  out << YAML::Key << "normalize_observations" << YAML::Value << l.normalize_observations;
  out << YAML::Key << "observation_clip" << YAML::Value << l.observation_clip;
  if (l.normalizer_window > 0)  // written only when set: older runs keep their hash
    out << YAML::Key << "normalizer_window" << YAML::Value << l.normalizer_window;
  out << YAML::Key << "threads" << YAML::Value << l.threads;
  out << YAML::EndMap;
  out << YAML::Key << "evaluation" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "every_env_steps" << YAML::Value << c.evaluation.every_env_steps;
  out << YAML::Key << "episodes" << YAML::Value << c.evaluation.episodes;
  out << YAML::Key << "seed" << YAML::Value << c.evaluation.seed;
  out << YAML::EndMap;
  out << YAML::Key << "checkpoint" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "every_seconds" << YAML::Value << c.checkpoint.every_seconds;
  out << YAML::Key << "replay" << YAML::Value << c.checkpoint.replay;
  out << YAML::Key << "keep" << YAML::Value << c.checkpoint.keep;
  out << YAML::EndMap;
  if (c.snapshots !=
      SnapshotRetentionOptions{}) {  // written only when set: older runs keep their hash
    out << YAML::Key << "snapshots" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "keep_last" << YAML::Value << c.snapshots.keep_last;
    out << YAML::Key << "keep_every" << YAML::Value << c.snapshots.keep_every;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

namespace {

// key path -> scalar text (sequences as flow text) of a to_yaml() document.
void flatten(const YAML::Node& node, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node)
      flatten(
          kv.second,
          prefix.empty() ? kv.first.as<std::string>() : prefix + "." + kv.first.as<std::string>(),
          out);
    return;
  }
  YAML::Emitter e;
  e << YAML::Flow << node;
  out.emplace_back(prefix, e.c_str());
}

}  // namespace

std::vector<std::string> config_differences(const TrainConfig& run, const TrainConfig& given) {
  std::vector<std::pair<std::string, std::string>> a, b;
  flatten(YAML::Load(to_yaml(run)), "", a);
  flatten(YAML::Load(to_yaml(given)), "", b);
  const auto find = [](const auto& list, const std::string& key) -> const std::string* {
    for (const auto& [k, v] : list)
      if (k == key) return &v;
    return nullptr;
  };
  std::vector<std::string> out;
  const auto budget = [](const std::string& k) {
    return k == "max_env_steps" || k == "max_minutes";
  };
  for (const auto& [k, v] : a) {
    if (budget(k)) continue;
    const std::string* w = find(b, k);
    if (!w)
      out.push_back(k + ": " + v + " in the run, not set in the given config");
    else if (*w != v)
      out.push_back(k + ": " + v + " in the run, " + *w + " given");
  }
  for (const auto& [k, v] : b)
    if (!budget(k) && !find(a, k)) out.push_back(k + ": not in the run, " + v + " given");
  return out;
}

std::string config_hash(const TrainConfig& config) {
  return common::to_hex(common::sha256(to_yaml(config))).substr(0, 16);
}

}  // namespace freefloat::training
