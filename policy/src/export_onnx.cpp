// ONNX export (opset 13, IR version 7). The graph mirrors Policy::torques():
// Sub/Div and a clamp for the normaliser (kept explicit rather than folded
// into the first Gemm: the clamp sits between them, and explicit nodes
// reproduce the C++ rounding), Gemm(transB = 1) per layer so the weights keep their
// (outputs x inputs) layout, Relu/Tanh, and a final Mul by the torque limits
// (tanh is nonlinear, so the scaling cannot be folded into the last Gemm).
// A policy with rate feedback adds MatMul (the gain-weighted rates), Sub and
// the same clamp to [-1, 1] before the Mul.
#include "freefloat/policy/export.hpp"

#include "freefloat/proto/onnx_subset.pb.h"

#include <string>
#include <vector>

namespace freefloat::policy {
namespace {

namespace onnx = freefloat::onnx_subset;

constexpr std::int64_t kIrVersion = 7;  // the IR version of ONNX 1.8, which introduced opset 13
constexpr std::int64_t kOpset = 13;

void add_tensor(onnx::GraphProto& graph, const std::string& name, std::vector<std::int64_t> dims,
                const float* data, std::size_t count) {
  onnx::TensorProto* t = graph.add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (const std::int64_t d : dims) t->add_dims(d);
  t->mutable_float_data()->Reserve(static_cast<int>(count));
  for (std::size_t i = 0; i < count; ++i) t->add_float_data(data[i]);
}

onnx::NodeProto* add_node(onnx::GraphProto& graph, const std::string& op,
                          std::vector<std::string> inputs, const std::string& output) {
  onnx::NodeProto* n = graph.add_node();
  n->set_op_type(op);
  n->set_name(output);
  for (std::string& in : inputs) n->add_input(std::move(in));
  n->add_output(output);
  return n;
}

// clamp(in, -c, c) = Relu(in + c) - Relu(in - c) - c: the same values as
// Clip (to float rounding), but readable by runtimes that only know the
// pre-opset-11 Clip with attributes (OpenCV 4.6 among them). `c` names a
// tensor; the intermediate nodes are named `stem`_*.
void add_clamp(onnx::GraphProto& g, const std::string& in, const std::string& c,
               const std::string& stem, const std::string& out) {
  add_node(g, "Add", {in, c}, stem + "_shift_up");
  add_node(g, "Relu", {stem + "_shift_up"}, stem + "_above_low");
  add_node(g, "Sub", {in, c}, stem + "_shift_down");
  add_node(g, "Relu", {stem + "_shift_down"}, stem + "_excess_high");
  add_node(g, "Sub", {stem + "_above_low", stem + "_excess_high"}, stem + "_shifted");
  add_node(g, "Sub", {stem + "_shifted", c}, out);
}

void set_io(onnx::ValueInfoProto* v, const std::string& name, std::int64_t features,
            const std::string& doc) {
  v->set_name(name);
  v->set_doc_string(doc);
  onnx::TypeProto::Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  t->mutable_shape()->add_dim()->set_dim_param("batch");
  t->mutable_shape()->add_dim()->set_dim_value(features);
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? "," : "") + names[i];
  return out;
}

void add_meta(onnx::ModelProto& model, const std::string& key, const std::string& value) {
  onnx::StringStringEntryProto* e = model.add_metadata_props();
  e->set_key(key);
  e->set_value(value);
}

// Refuses what a stateless graph cannot express.
void check_exportable(const PolicySnapshot& snapshot) {
  validate_snapshot(snapshot, "snapshot to export");
  if (snapshot.decision_interval != 1) {
    // One graph call is one control step of a stateless function; this
    // policy's network output must be held across calls, which the graph
    // cannot do, and running it every step would be another policy.
    throw std::invalid_argument(
        "snapshot to export: the policy decides every " +
        std::to_string(snapshot.decision_interval) +
        " control steps and holds its decision in between; an ONNX graph is stateless and "
        "cannot hold it. Export it with --format c (its _decide/_control pair does)");
  }
}

// The model's header: versions, producer, and the snapshot's metadata.
void describe_model(onnx::ModelProto& model, const PolicySnapshot& snapshot) {
  const SnapshotMetadata& meta = snapshot.metadata;
  model.set_ir_version(kIrVersion);
  onnx::OperatorSetIdProto* opset = model.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOpset);
  model.set_producer_name("freefloat");
  model.set_producer_version("0.1.0");
  model.set_domain("freefloat.policy");
  model.set_model_version(static_cast<std::int64_t>(meta.policy_version));
  model.set_doc_string(
      std::string(snapshot.rate_feedback.empty()
                      ? "freefloat policy: torques (N*m) = limits * tanh(MLP(normalise(obs))). "
                      : "freefloat policy: torques (N*m) = limits * clamp(tanh(MLP(normalise("
                        "obs))) - gain * obs[rate index], -1, 1). ") +
      "Model " + meta.model_name + ", scenario " + meta.scenario_name + ".");
  add_meta(model, "model_name", meta.model_name);
  add_meta(model, "scenario_name", meta.scenario_name);
  add_meta(model, "policy_version", std::to_string(meta.policy_version));
  add_meta(model, "training_step", std::to_string(meta.training_step));
  add_meta(model, "env_steps", std::to_string(meta.env_steps));
  add_meta(model, "run_id", meta.run_id);
  add_meta(model, "config_hash", meta.config_hash);
  add_meta(model, "observation_names", join(meta.observation_names));
  add_meta(model, "action_names", join(meta.action_names));
}

// (obs - mean) / stddev clipped to +-clip; returns the graph value it wrote.
std::string add_normalizer(onnx::GraphProto& g, const NormalizerState& norm, std::string x) {
  if (norm.mean.size() == 0) return x;
  const auto d = static_cast<std::int64_t>(norm.mean.size());
  add_tensor(g, "norm_mean", {d}, norm.mean.data(), norm.mean.size());
  add_tensor(g, "norm_stddev", {d}, norm.stddev.data(), norm.stddev.size());
  const Eigen::VectorXf clip = Eigen::VectorXf::Constant(d, norm.clip);
  add_tensor(g, "norm_clip", {d}, clip.data(), static_cast<std::size_t>(d));
  add_node(g, "Sub", {x, "norm_mean"}, "obs_centred");
  add_node(g, "Div", {"obs_centred", "norm_stddev"}, "obs_scaled");
  add_clamp(g, "obs_scaled", "norm_clip", "clip", "obs_normalised");
  return "obs_normalised";
}

// The MLP's layers after value x; returns its output's name.
std::string add_network(onnx::GraphProto& g, const NetworkWeights& net, std::string x) {
  for (std::size_t i = 0; i < net.layers.size(); ++i) {
    const DenseLayer& layer = net.layers[i];
    const std::string p = "layer" + std::to_string(i);
    // TensorProto data is row-major; the Eigen matrix is column-major.
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = layer.weight;
    add_tensor(g, p + "_weight", {w.rows(), w.cols()}, w.data(),
               static_cast<std::size_t>(w.size()));
    add_tensor(g, p + "_bias", {layer.bias.size()}, layer.bias.data(),
               static_cast<std::size_t>(layer.bias.size()));
    onnx::NodeProto* gemm = add_node(g, "Gemm", {x, p + "_weight", p + "_bias"}, p + "_linear");
    onnx::AttributeProto* trans_b = gemm->add_attribute();
    trans_b->set_name("transB");
    trans_b->set_type(onnx::AttributeProto::INT);
    trans_b->set_i(1);
    x = p + "_linear";
    if (layer.activation == Activation::kRelu) {
      add_node(g, "Relu", {x}, p + "_relu");
      x = p + "_relu";
    } else if (layer.activation == Activation::kTanh) {
      add_node(g, "Tanh", {x}, p + "_tanh");
      x = p + "_tanh";
    }
  }
  return x;
}

// action = clamp(h - obs S, -1, 1), S (obs x act) holding gain_k at
// (index_k, k): a MatMul picks and scales the rates, where Gather would
// need an opset many small runtimes lack.
std::string add_rate_feedback(onnx::GraphProto& g, const PolicySnapshot& snapshot, std::string x) {
  const RateFeedback& feedback = snapshot.rate_feedback;
  if (feedback.empty()) return x;
  const NetworkWeights& net = snapshot.network;
  const std::int64_t obs_dim = net.input_size(), act_dim = net.output_size();
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> select =
      Eigen::MatrixXf::Zero(obs_dim, act_dim);
  for (std::int64_t k = 0; k < act_dim; ++k)
    select(feedback.observation_index[static_cast<std::size_t>(k)], k) = feedback.gain(k);
  add_tensor(g, "rate_feedback_select", {obs_dim, act_dim}, select.data(),
             static_cast<std::size_t>(select.size()));
  const Eigen::VectorXf one = Eigen::VectorXf::Ones(act_dim);
  add_tensor(g, "action_bound", {act_dim}, one.data(), static_cast<std::size_t>(act_dim));
  add_node(g, "MatMul", {"obs", "rate_feedback_select"}, "rate_feedback");
  add_node(g, "Sub", {x, "rate_feedback"}, "action_unclamped");
  add_clamp(g, "action_unclamped", "action_bound", "action_clip", "action");
  return "action";
}

}  // namespace

std::string export_onnx(const PolicySnapshot& snapshot) {
  check_exportable(snapshot);
  const NetworkWeights& net = snapshot.network;
  const SnapshotMetadata& meta = snapshot.metadata;
  onnx::ModelProto model;
  describe_model(model, snapshot);

  onnx::GraphProto& g = *model.mutable_graph();
  g.set_name("freefloat_policy");
  set_io(g.add_input(), "obs", net.input_size(),
         "observations, one row each, layout: " + join(meta.observation_names));
  set_io(g.add_output(), "torques", net.output_size(),
         "joint torques in N*m: " + join(meta.action_names));

  std::string x = add_normalizer(g, snapshot.normalizer, "obs");
  x = add_network(g, net, x);
  x = add_rate_feedback(g, snapshot, x);
  add_tensor(g, "torque_limits", {snapshot.torque_limits.size()}, snapshot.torque_limits.data(),
             static_cast<std::size_t>(snapshot.torque_limits.size()));
  add_node(g, "Mul", {x, "torque_limits"}, "torques");
  return model.SerializeAsString();
}

}  // namespace freefloat::policy
