#include "freefloat/policy/snapshot.hpp"
#include "freefloat/policy/snapshot_proto.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/sealed_envelope.hpp"
#include "freefloat/proto/snapshot.pb.h"
#include "validate.hpp"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace freefloat::policy {
namespace {

std::string prefixed(std::string_view source, const std::string& message) {
  return std::string(source) + ": " + message;
}

proto::Activation to_proto(Activation a) {
  switch (a) {
    case Activation::kIdentity:
      return proto::ACTIVATION_IDENTITY;
    case Activation::kRelu:
      return proto::ACTIVATION_RELU;
    case Activation::kTanh:
      return proto::ACTIVATION_TANH;
  }
  return proto::ACTIVATION_UNSPECIFIED;
}

template <typename Field>
Eigen::VectorXf to_vector(const Field& values) {
  Eigen::VectorXf v(values.size());
  for (int i = 0; i < values.size(); ++i) v(i) = values.Get(i);
  return v;
}

proto::PolicySnapshot message_of(const PolicySnapshot& s) {
  proto::PolicySnapshot p;
  for (const DenseLayer& layer : s.network.layers) {
    proto::DenseLayer* l = p.add_layers();
    l->set_inputs(static_cast<std::uint32_t>(layer.weight.cols()));
    l->set_outputs(static_cast<std::uint32_t>(layer.weight.rows()));
    l->set_activation(to_proto(layer.activation));
    l->mutable_weight()->Reserve(static_cast<int>(layer.weight.size()));
    for (Eigen::Index r = 0; r < layer.weight.rows(); ++r) {
      for (Eigen::Index c = 0; c < layer.weight.cols(); ++c) l->add_weight(layer.weight(r, c));
    }
    for (Eigen::Index r = 0; r < layer.bias.size(); ++r) l->add_bias(layer.bias(r));
  }
  proto::Normalizer* n = p.mutable_normalizer();
  for (Eigen::Index i = 0; i < s.normalizer.mean.size(); ++i) n->add_mean(s.normalizer.mean(i));
  for (Eigen::Index i = 0; i < s.normalizer.stddev.size(); ++i)
    n->add_stddev(s.normalizer.stddev(i));
  n->set_clip(s.normalizer.clip);
  for (Eigen::Index i = 0; i < s.torque_limits.size(); ++i) p.add_torque_limits(s.torque_limits(i));
  if (!s.rate_feedback.empty()) {
    proto::RateFeedback* f = p.mutable_rate_feedback();
    for (const int index : s.rate_feedback.observation_index)
      f->add_observation_index(static_cast<std::uint32_t>(index));
    for (Eigen::Index i = 0; i < s.rate_feedback.gain.size(); ++i)
      f->add_gain(s.rate_feedback.gain(i));
  }
  if (s.decision_interval != 1)
    p.set_decision_interval(static_cast<std::uint32_t>(s.decision_interval));

  const SnapshotMetadata& m = s.metadata;
  p.set_model_name(m.model_name);
  p.set_model_description(m.model_description);
  p.set_scenario_name(m.scenario_name);
  for (const std::string& name : m.observation_names) p.add_observation_names(name);
  for (const std::string& name : m.action_names) p.add_action_names(name);
  p.set_policy_version(m.policy_version);
  p.set_training_step(m.training_step);
  p.set_env_steps(m.env_steps);
  p.set_config_hash(m.config_hash);
  p.set_run_id(m.run_id);
  p.set_created_unix_ms(m.created_unix_ms);
  return p;
}

PolicySnapshot snapshot_of(const proto::PolicySnapshot& p, std::string_view source) {
  PolicySnapshot s;
  for (int i = 0; i < p.layers_size(); ++i) {
    const proto::DenseLayer& l = p.layers(i);
    const std::uint64_t expected = std::uint64_t{l.inputs()} * l.outputs();
    if (l.inputs() == 0 || l.outputs() == 0 ||
        static_cast<std::uint64_t>(l.weight_size()) != expected) {
      std::ostringstream os;
      os << "layer " << i << " declares " << l.outputs() << " x " << l.inputs() << " but stores "
         << l.weight_size() << " weights (need outputs * inputs = " << expected << ", both > 0)";
      throw SnapshotError(prefixed(source, os.str()));
    }
    if (static_cast<std::uint64_t>(l.bias_size()) != l.outputs()) {
      std::ostringstream os;
      os << "layer " << i << " stores " << l.bias_size() << " biases for " << l.outputs()
         << " outputs";
      throw SnapshotError(prefixed(source, os.str()));
    }
    DenseLayer layer;
    switch (l.activation()) {
      case proto::ACTIVATION_IDENTITY:
        layer.activation = Activation::kIdentity;
        break;
      case proto::ACTIVATION_RELU:
        layer.activation = Activation::kRelu;
        break;
      case proto::ACTIVATION_TANH:
        layer.activation = Activation::kTanh;
        break;
      default: {
        std::ostringstream os;
        os << "layer " << i << " has activation code " << static_cast<int>(l.activation())
           << " (allowed: 1 identity, 2 relu, 3 tanh)";
        throw SnapshotError(prefixed(source, os.str()));
      }
    }
    layer.weight.resize(l.outputs(), l.inputs());
    int k = 0;
    for (Eigen::Index r = 0; r < layer.weight.rows(); ++r) {
      for (Eigen::Index c = 0; c < layer.weight.cols(); ++c) layer.weight(r, c) = l.weight(k++);
    }
    layer.bias = to_vector(l.bias());
    s.network.layers.push_back(std::move(layer));
  }
  s.normalizer.mean = to_vector(p.normalizer().mean());
  s.normalizer.stddev = to_vector(p.normalizer().stddev());
  s.normalizer.clip = p.normalizer().clip();
  s.torque_limits = to_vector(p.torque_limits());
  if (p.has_rate_feedback()) {
    for (const std::uint32_t index : p.rate_feedback().observation_index()) {
      // Larger than any network input; validate_snapshot names it.
      s.rate_feedback.observation_index.push_back(
          static_cast<int>(std::min<std::uint32_t>(index, 1U << 30)));
    }
    s.rate_feedback.gain = to_vector(p.rate_feedback().gain());
  }
  // 0 is proto3's "absent": every step. Larger than any allowed value stays
  // large so that validate_snapshot names it.
  s.decision_interval =
      p.decision_interval() == 0
          ? 1
          : static_cast<int>(std::min<std::uint32_t>(p.decision_interval(), 1U << 30));

  SnapshotMetadata& m = s.metadata;
  m.model_name = p.model_name();
  m.model_description = p.model_description();
  m.scenario_name = p.scenario_name();
  m.observation_names.assign(p.observation_names().begin(), p.observation_names().end());
  m.action_names.assign(p.action_names().begin(), p.action_names().end());
  m.policy_version = p.policy_version();
  m.training_step = p.training_step();
  m.env_steps = p.env_steps();
  m.config_hash = p.config_hash();
  m.run_id = p.run_id();
  m.created_unix_ms = p.created_unix_ms();
  return s;
}

// The oldest format that holds the snapshot (kSnapshotFormatVersion).
std::uint32_t format_version_of(const PolicySnapshot& s) {
  if (s.decision_interval != 1) return 3;
  return s.rate_feedback.empty() ? 1 : 2;
}

// The first bytes of every snapshot file: field 1 (magic) of the envelope,
// which protobuf writes first. Checked before parsing so that "not a
// snapshot" and "a damaged snapshot" get different messages.
std::string magic_prefix() {
  proto::SnapshotEnvelope e;
  e.set_magic(std::string(kSnapshotMagic));
  return e.SerializeAsString();
}

}  // namespace

void validate_snapshot(const PolicySnapshot& s, std::string_view source) {
  if (const std::string problem =
          detail::check_policy_parts(s.network, s.normalizer, s.torque_limits, s.rate_feedback);
      !problem.empty()) {
    throw SnapshotError(prefixed(source, "invalid policy: " + problem));
  }
  if (const std::string problem = detail::check_decision_interval(s.decision_interval);
      !problem.empty()) {
    throw SnapshotError(prefixed(source, "invalid policy: " + problem));
  }
  const SnapshotMetadata& m = s.metadata;
  const auto inputs = static_cast<std::size_t>(s.network.input_size());
  const auto outputs = static_cast<std::size_t>(s.network.output_size());
  if (m.observation_names.size() != inputs) {
    std::ostringstream os;
    os << "the observation layout names " << m.observation_names.size()
       << " entries but the network takes " << inputs << " inputs (need one name per input)";
    throw SnapshotError(prefixed(source, os.str()));
  }
  if (m.action_names.size() != outputs) {
    std::ostringstream os;
    os << "there are " << m.action_names.size() << " action names for " << outputs
       << " network outputs (need one name per output)";
    throw SnapshotError(prefixed(source, os.str()));
  }
}

std::string serialize_snapshot(const PolicySnapshot& snapshot) {
  validate_snapshot(snapshot, "snapshot to save");
  std::string payload;
  // Deterministic so that the same snapshot always has the same bytes and hash.
  {
    google::protobuf::io::StringOutputStream stream(&payload);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    if (!message_of(snapshot).SerializeToCodedStream(&coded)) {
      throw SnapshotError("snapshot could not be serialised (over 2 GiB?)");
    }
  }
  proto::SnapshotEnvelope envelope;
  common::seal(envelope, kSnapshotMagic, format_version_of(snapshot), std::move(payload));
  return envelope.SerializeAsString();
}

PolicySnapshot parse_snapshot(std::string_view bytes, std::string_view source) {
  static const std::string kPrefix = magic_prefix();
  if (bytes.size() < kPrefix.size() && std::string_view(kPrefix).starts_with(bytes)) {
    throw SnapshotError(prefixed(source, "snapshot is truncated (" + std::to_string(bytes.size()) +
                                             " bytes, ends inside the header)"));
  }
  if (bytes.substr(0, kPrefix.size()) != kPrefix) {
    throw SnapshotError(prefixed(
        source, "not a freefloat policy snapshot (the file does not start with the magic \"" +
                    std::string(kSnapshotMagic) + "\"; is it an ONNX export or another file?)"));
  }
  proto::SnapshotEnvelope envelope;
  const bool parsed = envelope.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()));
  // The version is read even from a damaged file when possible: a newer
  // format is the more useful diagnosis.
  if (envelope.format_version() > kSnapshotFormatVersion) {
    std::ostringstream os;
    os << "snapshot format version " << envelope.format_version()
       << " is newer than this build reads (up to " << kSnapshotFormatVersion
       << "); use a newer freefloat";
    throw SnapshotError(prefixed(source, os.str()));
  }
  const common::SealCheck seal = common::check_seal(envelope);
  if (!parsed || seal == common::SealCheck::kTruncated) {
    std::ostringstream os;
    os << "snapshot is truncated or damaged (" << bytes.size() << " bytes; payload "
       << envelope.payload().size() << " of " << envelope.payload_size()
       << " bytes); the file was cut short or overwritten, use another copy";
    throw SnapshotError(prefixed(source, os.str()));
  }
  if (envelope.format_version() == 0) {
    throw SnapshotError(prefixed(source, "snapshot has format version 0 (invalid; expected 1.." +
                                             std::to_string(kSnapshotFormatVersion) + ")"));
  }
  if (seal == common::SealCheck::kModified) {
    throw SnapshotError(
        prefixed(source, "snapshot checksum mismatch: payload SHA-256 is " +
                             common::to_hex(common::sha256(envelope.payload())) +
                             " but the file records " + common::to_hex(envelope.payload_sha256()) +
                             "; the file was modified or corrupted after it was written"));
  }
  proto::PolicySnapshot payload;
  if (!payload.ParseFromString(envelope.payload())) {
    throw SnapshotError(prefixed(source,
                                 "snapshot payload does not parse although its checksum "
                                 "matches (written by a broken tool?)"));
  }
  if (payload.has_rate_feedback() && envelope.format_version() < 2) {
    throw SnapshotError(prefixed(source,
                                 "snapshot says format version 1 but has rate feedback "
                                 "(a version 2 field); written by a broken tool?"));
  }
  if (payload.decision_interval() > 1 && envelope.format_version() < 3) {
    throw SnapshotError(prefixed(source, "snapshot says format version " +
                                             std::to_string(envelope.format_version()) +
                                             " but has a decision interval (a version 3 field); "
                                             "written by a broken tool?"));
  }
  PolicySnapshot snapshot = snapshot_of(payload, source);
  validate_snapshot(snapshot, source);
  return snapshot;
}

proto::PolicySnapshot to_proto(const PolicySnapshot& snapshot) {
  validate_snapshot(snapshot, "snapshot to send");
  return message_of(snapshot);
}

PolicySnapshot from_proto(const proto::PolicySnapshot& message, std::string_view source) {
  PolicySnapshot snapshot = snapshot_of(message, source);
  validate_snapshot(snapshot, source);
  return snapshot;
}

void save_snapshot(const PolicySnapshot& snapshot, const std::string& path) {
  common::write_file_atomically(path, serialize_snapshot(snapshot));
}

PolicySnapshot load_snapshot(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw SnapshotError(path + ": no such snapshot file");
  }
  std::string bytes;
  try {
    bytes = common::read_file(path);
  } catch (const std::exception& e) {
    throw SnapshotError(std::string("cannot read snapshot: ") + e.what());
  }
  return parse_snapshot(bytes, path);
}

}  // namespace freefloat::policy
