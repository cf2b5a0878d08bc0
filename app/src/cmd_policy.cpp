// `freefloat export` (a snapshot as ONNX or a C header), `freefloat
// policy-info` (a snapshot's metadata) and `freefloat bench policy`
// (inference latency and throughput). docs/policy.md shows their use.
#include "commands.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/sealed_envelope.hpp"
#include "freefloat/policy/export.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/proto/snapshot.pb.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::app {
namespace {

struct ExportOptions {
  std::string policy;
  std::string format;
  std::string out;
  std::string prefix = "ffpolicy";
};

void run_export(const ExportOptions& o) {
  const policy::PolicySnapshot s = policy::load_snapshot(o.policy);
  const std::string bytes =
      o.format == "onnx" ? policy::export_onnx(s) : policy::export_c_header(s, o.prefix);
  common::write_file_atomically(o.out, bytes);
  std::cout << "wrote " << o.out << " (" << o.format << ", " << bytes.size() << " bytes, "
            << s.network.input_size() << " observations -> " << s.network.output_size()
            << " torques)\n";
}

std::string iso_utc(std::int64_t unix_ms) {
  if (unix_ms == 0) return "unknown";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const char* activation(policy::Activation a) {
  switch (a) {
    case policy::Activation::kIdentity:
      return "identity";
    case policy::Activation::kRelu:
      return "relu";
    case policy::Activation::kTanh:
      return "tanh";
  }
  return "?";
}

void run_policy_info(const std::string& path, bool as_json) {
  const policy::PolicySnapshot s = policy::load_snapshot(path);  // verifies everything
  proto::SnapshotEnvelope envelope;
  envelope.ParseFromString(common::read_file(path));
  const policy::SnapshotMetadata& m = s.metadata;
  std::int64_t parameters = 0;
  std::ostringstream shape;
  shape << s.network.input_size();
  nlohmann::json layers = nlohmann::json::array();
  for (const policy::DenseLayer& l : s.network.layers) {
    parameters += l.weight.size() + l.bias.size();
    shape << " -> " << l.weight.rows() << " " << activation(l.activation);
    layers.push_back({{"inputs", l.weight.cols()},
                      {"outputs", l.weight.rows()},
                      {"activation", activation(l.activation)}});
  }
  std::vector<float> limits(s.torque_limits.data(),
                            s.torque_limits.data() + s.torque_limits.size());
  const bool normalised = s.normalizer.mean.size() > 0;
  nlohmann::json feedback;  // null without rate feedback
  std::ostringstream feedback_text;
  for (std::size_t k = 0; k < s.rate_feedback.observation_index.size(); ++k) {
    const int index = s.rate_feedback.observation_index[k];
    const float gain = s.rate_feedback.gain(static_cast<Eigen::Index>(k));
    const std::string& name = m.observation_names[static_cast<std::size_t>(index)];
    feedback.push_back({{"action", m.action_names[k]},
                        {"observation_index", index},
                        {"observation_name", name},
                        {"gain", gain}});
    feedback_text << " " << m.action_names[k] << "-=" << gain << "*" << name;
  }
  if (as_json) {
    nlohmann::json j = {
        {"file", path},
        {"format_version", envelope.format_version()},
        {"payload_sha256", common::to_hex(envelope.payload_sha256())},
        {"model_name", m.model_name},
        {"model_description", m.model_description},
        {"scenario_name", m.scenario_name},
        {"observation_names", m.observation_names},
        {"action_names", m.action_names},
        {"policy_version", m.policy_version},
        {"training_step", m.training_step},
        {"env_steps", m.env_steps},
        {"config_hash", m.config_hash},
        {"run_id", m.run_id},
        {"created_unix_ms", m.created_unix_ms},
        {"created", iso_utc(m.created_unix_ms)},
        {"layers", layers},
        {"parameters", parameters},
        {"normalizer", normalised ? nlohmann::json{{"clip", s.normalizer.clip}} : nlohmann::json()},
        {"torque_limits", limits},
        {"rate_feedback", feedback},
        {"decision_interval", s.decision_interval}};
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "snapshot:        " << path << " (format " << envelope.format_version()
            << ", payload sha256 " << common::to_hex(envelope.payload_sha256()) << ")\n"
            << "model:           " << m.model_name << " (description " << m.model_description.size()
            << " bytes)\n"
            << "scenario:        " << m.scenario_name << "\n"
            << "policy version:  " << m.policy_version << "\n"
            << "training step:   " << m.training_step << "\n"
            << "env steps:       " << m.env_steps << "\n"
            << "run id:          " << m.run_id << "\n"
            << "config hash:     " << m.config_hash << "\n"
            << "created:         " << iso_utc(m.created_unix_ms) << "\n"
            << "network:         " << shape.str() << " (" << parameters << " parameters)\n"
            << "normaliser:      "
            << (normalised ? "per-input mean/stddev, clip " + std::to_string(s.normalizer.clip)
                           : std::string("none"))
            << "\n"
            << "rate feedback:  "
            << (feedback.is_null() ? std::string(" none") : feedback_text.str()) << "\n"
            << "decision:        every " << s.decision_interval << " control step"
            << (s.decision_interval == 1 ? "" : "s (held in between; rate feedback every step)")
            << "\n"
            << "actions (limit N*m):";
  for (std::size_t i = 0; i < m.action_names.size(); ++i) {
    std::cout << " " << m.action_names[i] << "=" << limits[i];
  }
  std::cout << "\nobservation layout:\n";
  for (std::size_t i = 0; i < m.observation_names.size(); ++i) {
    std::cout << "  " << i << "  " << m.observation_names[i] << "\n";
  }
}

struct BenchOptions {
  std::string policy;  // empty: a random policy of the sizes below
  int obs_dim = 32;
  int act_dim = 6;
  std::string hidden = "400,300";
  int batch = 256;
  double seconds = 2.0;
  std::uint64_t seed = 1;
};

std::vector<int> parse_hidden(const std::string& text) {
  std::vector<int> sizes;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || v < 1 || v > 65536) {
      throw std::invalid_argument("--hidden \"" + text + "\": \"" + item +
                                  "\" is not a layer size (a comma-separated list of integers "
                                  "1..65536, e.g. 400,300)");
    }
    sizes.push_back(v);
  }
  return sizes;
}

double percentile(std::vector<double>& sorted_us, double q) {
  const auto i = static_cast<std::size_t>(q * static_cast<double>(sorted_us.size() - 1) + 0.5);
  return sorted_us[std::min(i, sorted_us.size() - 1)];
}

void run_bench_policy(const BenchOptions& o) {
  policy::PolicySnapshot snapshot;
  if (o.policy.empty()) {
    policy::RandomPolicyOptions r;
    r.observation_size = o.obs_dim;
    r.action_size = o.act_dim;
    r.hidden = parse_hidden(o.hidden);
    r.seed = o.seed;
    snapshot = policy::make_random_snapshot(r);
  } else {
    snapshot = policy::load_snapshot(o.policy);
  }
  const policy::Policy pol(snapshot);
  auto ws = pol.make_workspace(o.batch);
  std::ostringstream shape;
  shape << pol.observation_size();
  for (const auto& l : snapshot.network.layers) shape << "-" << l.weight.rows();
  common::Rng rng(o.seed);
  Eigen::MatrixXf obs(pol.observation_size(), o.batch);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal());
  Eigen::MatrixXf out(pol.action_size(), o.batch);
  Eigen::VectorXf tau(pol.action_size());
  using Clock = std::chrono::steady_clock;
  const auto budget = std::chrono::duration<double>(o.seconds);

  // Single observation: each call timed on its own.
  std::vector<double> us;
  us.reserve(1 << 20);
  for (int w = 0; w < 100; ++w) pol.torques(obs.col(w % o.batch), tau, ws);
  for (auto start = Clock::now(); Clock::now() - start < budget && us.size() < us.capacity();) {
    const auto t0 = Clock::now();
    pol.torques(obs.col(static_cast<Eigen::Index>(us.size() % o.batch)), tau, ws);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  nlohmann::json single = {{"bench", "policy"},
                           {"case", "single"},
                           {"network", shape.str()},
                           {"calls", us.size()},
                           {"median_us", percentile(us, 0.5)},
                           {"p99_us", percentile(us, 0.99)},
                           {"max_us", us.back()}};
  std::cout << single.dump() << std::endl;

  // Batch: whole act_batch calls (one GEMM per layer).
  // CPU time as well as wall time: on a shared machine the wall-clock rate
  // includes time spent descheduled, the CPU-time rate does not.
  struct Timing {
    std::int64_t calls;
    double wall_s;
    double cpu_s;
  };
  auto time_batches = [&](auto&& body) {
    body();
    std::int64_t calls = 0;
    const std::clock_t cpu0 = std::clock();
    const auto start = Clock::now();
    auto now = start;
    while (now - start < budget) {
      body();
      ++calls;
      now = Clock::now();
    }
    return Timing{calls, std::chrono::duration<double>(now - start).count(),
                  static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC};
  };
  const auto [calls, elapsed, cpu] = time_batches([&] { pol.torques_batch(obs, out, ws); });
  std::cout << nlohmann::json{{"bench", "policy"},
                              {"case", "batch"},
                              {"network", shape.str()},
                              {"batch", o.batch},
                              {"calls", calls},
                              {"batch_us", 1e6 * elapsed / static_cast<double>(calls)},
                              {"obs_per_s", static_cast<double>(calls) * o.batch / elapsed},
                              {"obs_per_cpu_s", static_cast<double>(calls) * o.batch / cpu}}
                   .dump()
            << std::endl;
  // The same observations through single calls, to show what batching buys.
  const auto [calls1, elapsed1, cpu1] = time_batches([&] {
    for (Eigen::Index c = 0; c < obs.cols(); ++c) pol.torques(obs.col(c), tau, ws);
  });
  std::cout << nlohmann::json{{"bench", "policy"},
                              {"case", "batch_as_single_calls"},
                              {"network", shape.str()},
                              {"batch", o.batch},
                              {"calls", calls1},
                              {"obs_per_s", static_cast<double>(calls1) * o.batch / elapsed1},
                              {"obs_per_cpu_s", static_cast<double>(calls1) * o.batch / cpu1}}
                   .dump()
            << std::endl;
}

struct RandomOptions {
  std::string out;
  int obs_dim = 32;
  int act_dim = 6;
  std::string hidden = "400,300";
  std::uint64_t seed = 1;
};

void run_policy_random(const RandomOptions& o) {
  policy::RandomPolicyOptions r;
  r.observation_size = o.obs_dim;
  r.action_size = o.act_dim;
  r.hidden = parse_hidden(o.hidden);
  r.seed = o.seed;
  policy::PolicySnapshot s = policy::make_random_snapshot(r);
  s.metadata.created_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count();
  policy::save_snapshot(s, o.out);
  std::cout << "wrote " << o.out << " (random untrained policy, seed " << o.seed << ")\n";
}

}  // namespace

void register_policy_commands(CLI::App& app, CLI::App& bench) {
  auto eo = std::make_shared<ExportOptions>();
  CLI::App* e = app.add_subcommand(
      "export", "Export a policy snapshot as an ONNX model or a C99 header (docs/policy.md)");
  e->add_option("--policy", eo->policy, "Snapshot file (.pb)")->required();
  e->add_option("--format", eo->format, "onnx or c")
      ->required()
      ->check(CLI::IsMember({"onnx", "c"}));
  e->add_option("--out", eo->out, "Output file (.onnx or .h)")->required();
  e->add_option("--prefix", eo->prefix, "C export: name prefix of macros, arrays and function")
      ->capture_default_str();
  e->callback([eo] { run_export(*eo); });

  auto path = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  CLI::App* i = app.add_subcommand("policy-info", "Print a policy snapshot's metadata (verified)");
  i->add_option("--policy", *path, "Snapshot file (.pb)")->required();
  i->add_flag("--json", *as_json, "Print one JSON object instead of text");
  i->callback([path, as_json] { run_policy_info(*path, *as_json); });

  auto ro = std::make_shared<RandomOptions>();
  CLI::App* r = app.add_subcommand(
      "policy-random",
      "Write a random, untrained policy snapshot (to try export, runtimes and tools)");
  r->add_option("--out", ro->out, "Snapshot file to write (.pb)")->required();
  r->add_option("--obs-dim", ro->obs_dim, "Observation size")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  r->add_option("--act-dim", ro->act_dim, "Action size")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  r->add_option("--hidden", ro->hidden, "Hidden layer sizes, comma-separated")
      ->capture_default_str();
  r->add_option("--seed", ro->seed, "Seed of the weights")->capture_default_str();
  r->callback([ro] { run_policy_random(*ro); });

  auto bo = std::make_shared<BenchOptions>();
  CLI::App* b = bench.add_subcommand(
      "policy", "Policy inference: single-observation latency (median, p99) and batch throughput");
  b->add_option("--policy", bo->policy, "Snapshot to time (default: a random policy)");
  b->add_option("--obs-dim", bo->obs_dim, "Observation size")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  b->add_option("--act-dim", bo->act_dim, "Action size")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  b->add_option("--hidden", bo->hidden, "Hidden layer sizes, comma-separated")
      ->capture_default_str();
  b->add_option("--batch", bo->batch, "Batch size")
      ->check(CLI::Range(1, 1 << 16))
      ->capture_default_str();
  b->add_option("--seconds", bo->seconds, "Timed duration per case")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  b->add_option("--seed", bo->seed, "Seed of the random policy and inputs")->capture_default_str();
  b->callback([bo] { run_bench_policy(*bo); });
}

}  // namespace freefloat::app
