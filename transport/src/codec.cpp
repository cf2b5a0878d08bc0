#include "freefloat/transport/codec.hpp"

#include "crc32c.hpp"

#include <google/protobuf/stubs/logging.h>
#include <google/protobuf/unknown_field_set.h>

#include <bit>
#include <climits>
#include <cstdio>
#include <stdexcept>

namespace freefloat::transport {

// Each packed repeated field costs a tag byte and a length varint (<= 5
// bytes); each scalar at most a tag and 10 bytes; an EpisodeSummary is 9
// fields of at most 11 bytes inside its own tag and length.
std::size_t largest_batch_frame_bytes(const Expectations& want, std::uint32_t transitions) {
  constexpr std::size_t kFieldOverhead = 1 + 5;
  constexpr std::size_t kScalar = 1 + 10;
  constexpr std::size_t kEpisode = kFieldOverhead + 9 * kScalar;
  const std::size_t n = transitions;
  const std::size_t header = kFieldOverhead + 3 * kScalar + want.run_id.size();
  const std::size_t floats = 4 * n * (2 * std::size_t{want.obs_dim} + want.act_dim + 2);
  return header + 7 * kScalar + 7 * kFieldOverhead + floats + 2 * n + n * kEpisode +
         kFrameTrailerBytes;
}

namespace {

using google::protobuf::RepeatedField;

std::string num(std::uint64_t v) { return std::to_string(v); }
std::string num_float(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", static_cast<double>(v));
  return buf;
}

Status reject(RejectReason r, std::string detail) { return Status::rejected(r, std::move(detail)); }

// Branch-free so the compiler vectorises it: the check runs over every value
// of every batch the learner receives (about 100 floats per transition).
bool all_finite(const float* p, std::size_t n) {
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t bits = std::bit_cast<std::uint32_t>(p[i]);
    bad |= static_cast<std::uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  return bad == 0;
}

bool all_finite(const RepeatedField<float>& f) {
  return all_finite(f.data(), static_cast<std::size_t>(f.size()));
}

bool finite(double v) {
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(v);
  return (bits & 0x7ff0000000000000ull) != 0x7ff0000000000000ull;
}

bool all_within(const RepeatedField<float>& f, float bound) {
  std::uint32_t bad = 0;
  for (float v : f) bad |= static_cast<std::uint32_t>(!(v >= -bound && v <= bound));
  return bad == 0;
}

bool all_in_unit_range(const RepeatedField<float>& f) {
  std::uint32_t bad = 0;
  for (float v : f) bad |= static_cast<std::uint32_t>(!(v >= -1.0f && v <= 1.0f));
  return bad == 0;
}

// Size checks before parsing: protobuf takes an int length, and the limit
// bounds what one frame can make us allocate.
Status check_size(std::string_view frame, const Expectations& want, const char* what) {
  if (frame.size() > want.max_frame_bytes || frame.size() > static_cast<std::size_t>(INT_MAX)) {
    return reject(RejectReason::kTooLarge, std::string(what) + " frame of " + num(frame.size()) +
                                               " bytes exceeds the limit of " +
                                               num(want.max_frame_bytes) + " bytes");
  }
  return Status::accepted();
}

// The trailer is field 15 (wire type 5, fixed32): tag byte 0x7d, then the
// CRC-32C of everything before the tag, little-endian.
constexpr unsigned char kTrailerTag = (15u << 3) | 5u;

template <class Message>
Status parse(std::string_view frame, const Expectations& want, Message& out, const char* what) {
  if (Status s = check_size(frame, want, what); !s) {
    out.Clear();
    return s;
  }
  const std::size_t n = frame.size();
  if (n < kFrameTrailerBytes || static_cast<unsigned char>(frame[n - 5]) != kTrailerTag) {
    out.Clear();
    return reject(RejectReason::kMalformed, std::string(what) + " frame of " + num(n) +
                                                " bytes does not end with the crc32c trailer "
                                                "(truncated, or not a freefloat frame)");
  }
  std::uint32_t stored = 0;
  for (int k = 0; k < 4; ++k) {
    stored |= std::uint32_t{static_cast<unsigned char>(frame[n - 4 + k])} << (8 * k);
  }
  const std::uint32_t computed = detail::crc32c(frame.data(), n - kFrameTrailerBytes);
  if (stored != computed) {
    out.Clear();
    return reject(RejectReason::kMalformed, std::string(what) + " frame of " + num(n) +
                                                " bytes fails its checksum (corrupted or "
                                                "truncated in transit)");
  }
  // Protobuf logs every invalid UTF-8 string field it parses (Header.run_id
  // is a string): without this a hostile peer with a valid checksum could
  // flood the log, which must get one line per cause (RejectCounter).
  const google::protobuf::LogSilencer quiet;
  if (!out.ParseFromArray(frame.data(), static_cast<int>(n - kFrameTrailerBytes))) {
    out.Clear();
    return reject(RejectReason::kMalformed, std::string(what) + " frame of " + num(n) +
                                                " bytes is not a valid protobuf message");
  }
  if (!out.has_header()) {
    return reject(RejectReason::kMalformed,
                  std::string(what) + " has no Header (field 1); is the sender a freefloat " +
                      "cluster process of schema version " + num(want.schema_version) + "?");
  }
  return Status::accepted();
}

template <class Message>
void encode_frame(const Message& message, std::string& out) {
  // A message that came off the wire may hold a crc or unknown fields, which
  // would not be the last bytes; re-encode a clean copy (rare path).
  if (message.crc32c() != 0 || !message.GetReflection()->GetUnknownFields(message).empty()) {
    Message clean = message;
    clean.set_crc32c(0);
    clean.GetReflection()->MutableUnknownFields(&clean)->Clear();
    encode_frame(clean, out);
    return;
  }
  out.clear();
  if (!message.SerializeToString(&out)) {
    throw std::runtime_error("cannot serialise " + message.GetTypeName() + " (over 2 GiB)");
  }
  const std::uint32_t crc = detail::crc32c(out.data(), out.size());
  out.push_back(static_cast<char>(kTrailerTag));
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((crc >> (8 * k)) & 0xffu));
}

}  // namespace

std::string_view reason_label(RejectReason reason) {
  switch (reason) {
    case RejectReason::kMalformed:
      return "malformed";
    case RejectReason::kSchemaVersion:
      return "schema_version";
    case RejectReason::kRunId:
      return "run_id";
    case RejectReason::kConfigHash:
      return "config_hash";
    case RejectReason::kShape:
      return "shape";
    case RejectReason::kInconsistentLengths:
      return "lengths";
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kTooLarge:
      return "too_large";
  }
  return "unknown";
}

Status check_header(const proto::Header& header, const Expectations& want, HeaderMatch match) {
  if (header.schema_version() != want.schema_version) {
    return reject(RejectReason::kSchemaVersion,
                  "schema version " + num(header.schema_version()) + ", this build speaks " +
                      num(want.schema_version) + " (docs/protocol.md, Versioning)");
  }
  const bool wild = match == HeaderMatch::kAllowWildcards;
  if (header.run_id() != want.run_id &&
      !(wild && (header.run_id().empty() || want.run_id.empty()))) {
    return reject(RejectReason::kRunId, "run id '" + header.run_id().substr(0, 64) +
                                            "', this process belongs to run '" + want.run_id + "'");
  }
  if (header.config_hash() != want.config_hash &&
      !(wild && (header.config_hash() == 0 || want.config_hash == 0))) {
    return reject(RejectReason::kConfigHash, "config hash " + num(header.config_hash()) +
                                                 ", expected " + num(want.config_hash) +
                                                 " (sender runs a different config)");
  }
  return Status::accepted();
}

Status validate_batch(const proto::TransitionBatch& b, const Expectations& want) {
  if (Status s = check_header(b.header(), want, HeaderMatch::kStrict); !s) return s;
  if (b.actor_id() > want.max_actor_id) {
    return reject(RejectReason::kOutOfRange, "actor id " + num(b.actor_id()) +
                                                 " is beyond the largest allowed, " +
                                                 num(want.max_actor_id));
  }
  if (b.obs_dim() != want.obs_dim || b.act_dim() != want.act_dim) {
    return reject(RejectReason::kShape, "actor " + num(b.actor_id()) + " sends obs_dim " +
                                            num(b.obs_dim()) + " / act_dim " + num(b.act_dim()) +
                                            ", the learner expects " + num(want.obs_dim) + " / " +
                                            num(want.act_dim));
  }
  const std::uint64_t n = static_cast<std::uint64_t>(b.reward_size());
  if (n > want.max_transitions ||
      static_cast<std::uint64_t>(b.episodes_size()) > want.max_transitions) {
    return reject(RejectReason::kTooLarge,
                  "batch of " + num(n) + " transitions / " + num(b.episodes_size()) +
                      " episodes exceeds the limit of " + num(want.max_transitions));
  }
  const std::uint64_t obs_len = n * want.obs_dim;
  const std::uint64_t act_len = n * want.act_dim;
  if (static_cast<std::uint64_t>(b.obs_size()) != obs_len ||
      static_cast<std::uint64_t>(b.next_obs_size()) != obs_len ||
      static_cast<std::uint64_t>(b.action_size()) != act_len ||
      static_cast<std::uint64_t>(b.terminated_size()) != n ||
      static_cast<std::uint64_t>(b.truncated_size()) != n ||
      static_cast<std::uint64_t>(b.discount_size()) != n) {
    return reject(RejectReason::kInconsistentLengths,
                  "batch of " + num(n) + " rewards has " + num(b.obs_size()) + " obs, " +
                      num(b.next_obs_size()) + " next_obs, " + num(b.action_size()) + " action, " +
                      num(b.terminated_size()) + " terminated, " + num(b.truncated_size()) +
                      " truncated, " + num(b.discount_size()) + " discount values; expected " +
                      num(obs_len) + ", " + num(obs_len) + ", " + num(act_len) + ", " + num(n) +
                      ", " + num(n) + ", " + num(n));
  }
  if (!all_finite(b.obs()) || !all_finite(b.next_obs()) || !all_finite(b.action()) ||
      !all_finite(b.reward()) || !all_finite(b.discount())) {
    return reject(RejectReason::kNonFinite,
                  "batch from actor " + num(b.actor_id()) + " contains NaN or Inf values");
  }
  for (const proto::EpisodeSummary& e : b.episodes()) {
    if (!finite(e.episode_return()) || !finite(e.min_distance_m()) ||
        !finite(e.min_orientation_deg())) {
      return reject(RejectReason::kNonFinite, "episode summary from actor " + num(b.actor_id()) +
                                                  " contains NaN or Inf values");
    }
  }
  for (const float d : b.discount()) {
    if (!(d >= 0.0f && d <= 1.0f)) {
      return reject(RejectReason::kOutOfRange,
                    "batch from actor " + num(b.actor_id()) +
                        " has a discount outside [0, 1]: " + std::to_string(d));
    }
  }
  if (b.env_steps() >
      static_cast<std::uint64_t>(b.reward_size()) * want.max_env_steps_per_transition) {
    return reject(RejectReason::kOutOfRange,
                  "batch from actor " + num(b.actor_id()) + " claims " + num(b.env_steps()) +
                      " env steps for " + num(static_cast<std::uint64_t>(b.reward_size())) +
                      " transitions (at most " + num(want.max_env_steps_per_transition) +
                      " per transition, the longest decision interval)");
  }
  if (!all_within(b.reward(), want.max_abs_reward)) {
    return reject(RejectReason::kOutOfRange, "batch from actor " + num(b.actor_id()) +
                                                 " has a reward beyond +-" +
                                                 num_float(want.max_abs_reward));
  }
  if (!all_within(b.obs(), want.max_abs_observation) ||
      !all_within(b.next_obs(), want.max_abs_observation)) {
    return reject(RejectReason::kOutOfRange, "batch from actor " + num(b.actor_id()) +
                                                 " has an observation beyond +-" +
                                                 num_float(want.max_abs_observation));
  }
  if (!all_in_unit_range(b.action())) {
    return reject(RejectReason::kOutOfRange,
                  "batch from actor " + num(b.actor_id()) +
                      " has actions outside [-1, 1] (actions are sent in policy units)");
  }
  return Status::accepted();
}

Status validate_weights(const proto::PolicyWeights& w, const Expectations& want) {
  if (Status s = check_header(w.header(), want, HeaderMatch::kStrict); !s) return s;
  if (!w.has_policy() || w.policy().layers_size() == 0) {
    return reject(RejectReason::kMalformed,
                  "weights version " + num(w.version()) + " carry no network layers");
  }
  const proto::PolicySnapshot& p = w.policy();
  const auto& layers = p.layers();
  if (layers[0].inputs() != want.obs_dim || layers[layers.size() - 1].outputs() != want.act_dim) {
    return reject(RejectReason::kShape, "weights version " + num(w.version()) + " map " +
                                            num(layers[0].inputs()) + " inputs to " +
                                            num(layers[layers.size() - 1].outputs()) +
                                            " outputs, expected obs_dim " + num(want.obs_dim) +
                                            " and act_dim " + num(want.act_dim));
  }
  for (int i = 0; i < layers.size(); ++i) {
    const proto::DenseLayer& l = layers[i];
    const std::string where = "weights version " + num(w.version()) + " layer " + num(i);
    if (i > 0 && l.inputs() != layers[i - 1].outputs()) {
      return reject(RejectReason::kInconsistentLengths,
                    where + " has " + num(l.inputs()) + " inputs but the previous layer has " +
                        num(layers[i - 1].outputs()) + " outputs");
    }
    if (static_cast<std::uint64_t>(l.weight_size()) !=
            std::uint64_t{l.inputs()} * std::uint64_t{l.outputs()} ||
        static_cast<std::uint64_t>(l.bias_size()) != l.outputs()) {
      return reject(RejectReason::kInconsistentLengths,
                    where + " has " + num(l.weight_size()) + " weights and " + num(l.bias_size()) +
                        " biases, expected " + num(std::uint64_t{l.inputs()} * l.outputs()) +
                        " and " + num(l.outputs()));
    }
    if (!proto::Activation_IsValid(l.activation()) ||
        l.activation() == proto::ACTIVATION_UNSPECIFIED) {
      return reject(RejectReason::kOutOfRange, where + " has activation " +
                                                   std::to_string(l.activation()) +
                                                   ", allowed: identity (1), relu (2), tanh (3)");
    }
    if (!all_finite(l.weight()) || !all_finite(l.bias())) {
      return reject(RejectReason::kNonFinite, where + " contains NaN or Inf values");
    }
  }
  const proto::Normalizer& norm = p.normalizer();
  const auto ns = static_cast<std::uint64_t>(norm.mean_size());
  if (ns != static_cast<std::uint64_t>(norm.stddev_size()) || (ns != 0 && ns != want.obs_dim)) {
    return reject(RejectReason::kInconsistentLengths,
                  "weights version " + num(w.version()) + " normaliser has " + num(ns) +
                      " means and " + num(norm.stddev_size()) + " stddevs, expected 0 or " +
                      num(want.obs_dim) + " of each");
  }
  if (!all_finite(norm.mean()) || !all_finite(norm.stddev()) || !finite(norm.clip())) {
    return reject(RejectReason::kNonFinite,
                  "weights version " + num(w.version()) + " normaliser contains NaN or Inf");
  }
  return Status::accepted();
}

Status decode_batch(std::string_view frame, const Expectations& want, proto::TransitionBatch& out) {
  if (Status s = parse(frame, want, out, "TransitionBatch"); !s) return s;
  return validate_batch(out, want);
}

Status decode_weights(std::string_view frame, const Expectations& want, proto::PolicyWeights& out) {
  if (Status s = parse(frame, want, out, "PolicyWeights"); !s) return s;
  return validate_weights(out, want);
}

namespace {

// The evaluator's report: sizes bounded, every number finite, rates in
// [0, 1], one result per episode with its target (and obstacle) position.
Status validate_evaluation(const proto::EvaluationReport& r) {
  constexpr std::uint64_t kMaxEpisodes = 100000;
  constexpr std::size_t kMaxScenarioBytes = 256;
  const std::string where = "evaluation of policy " + num(r.policy_version());
  if (r.policy_version() == 0) {
    return reject(RejectReason::kOutOfRange, "evaluation report names policy version 0");
  }
  if (!r.has_summary()) return reject(RejectReason::kMalformed, where + " carries no summary");
  const proto::EvaluationSummary& e = r.summary();
  if (e.episodes() == 0 || e.episodes() > kMaxEpisodes) {
    return reject(RejectReason::kOutOfRange, where + " has " + num(e.episodes()) +
                                                 " episodes, expected 1.." + num(kMaxEpisodes));
  }
  if (e.scenario().size() > kMaxScenarioBytes) {
    return reject(RejectReason::kTooLarge,
                  where + " names a scenario of " + num(e.scenario().size()) + " bytes");
  }
  if (static_cast<std::uint64_t>(e.results_size()) != e.episodes() ||
      e.diverged_episodes() > e.episodes()) {
    return reject(RejectReason::kInconsistentLengths,
                  where + " has " + num(static_cast<std::uint64_t>(e.results_size())) +
                      " episode results and " + num(e.diverged_episodes()) + " diverged for " +
                      num(e.episodes()) + " episodes");
  }
  for (const double v :
       {e.success_rate(), e.capture_avoid_rate(), e.min_d_mean(), e.min_theta_deg_mean(),
        e.final_d_mean(), e.return_mean(), e.joint_rate_sq_mean(), e.time_to_capture_mean()}) {
    if (!finite(v)) return reject(RejectReason::kNonFinite, where + " contains NaN or Inf");
  }
  for (const double rate : {e.success_rate(), e.capture_avoid_rate()}) {
    if (rate < 0.0 || rate > 1.0) {
      return reject(RejectReason::kOutOfRange, where + " has a rate outside [0, 1]");
    }
  }
  for (int i = 0; i < e.results_size(); ++i) {
    const proto::EpisodeEvaluation& x = e.results(i);
    const std::string episode = where + ", episode " + num(static_cast<std::uint64_t>(i));
    if (x.target_position_size() != 3 ||
        (x.obstacle_position_size() != 0 && x.obstacle_position_size() != 3)) {
      return reject(RejectReason::kInconsistentLengths,
                    episode + " needs a 3-value target position (and 0 or 3 obstacle values)");
    }
    bool ok = finite(x.episode_return()) && finite(x.final_d()) && finite(x.final_theta()) &&
              finite(x.min_d()) && finite(x.min_theta()) && finite(x.joint_rate_sq()) &&
              finite(x.time_to_capture());
    for (const double v : x.target_position()) ok = ok && finite(v);
    for (const double v : x.obstacle_position()) ok = ok && finite(v);
    if (!ok) return reject(RejectReason::kNonFinite, episode + " contains NaN or Inf");
  }
  return Status::accepted();
}

}  // namespace

Status decode_request(std::string_view frame, const Expectations& want, proto::Request& out) {
  if (Status s = parse(frame, want, out, "Request"); !s) return s;
  if (Status s = check_header(out.header(), want, HeaderMatch::kAllowWildcards); !s) return s;
  switch (out.body_case()) {
    case proto::Request::kJoin: {
      const proto::JoinRequest& j = out.join();
      if (j.obs_dim() != want.obs_dim || j.act_dim() != want.act_dim) {
        return reject(RejectReason::kShape, "actor " + num(j.actor_id()) + " joins with obs_dim " +
                                                num(j.obs_dim()) + " / act_dim " +
                                                num(j.act_dim()) + ", the learner runs " +
                                                num(want.obs_dim) + " / " + num(want.act_dim));
      }
      if (j.config_hash() != want.config_hash) {
        return reject(RejectReason::kConfigHash,
                      "actor " + num(j.actor_id()) + " joins with config hash " +
                          num(j.config_hash()) + ", the learner's is " + num(want.config_hash) +
                          " (start the actor with the learner's config)");
      }
      return Status::accepted();
    }
    case proto::Request::kStatus:
    case proto::Request::kSnapshot:
      return Status::accepted();
    case proto::Request::kEvaluation:
      return validate_evaluation(out.evaluation());
    case proto::Request::BODY_NOT_SET:
      break;
  }
  return reject(RejectReason::kMalformed,
                "Request carries no known body (join, status, snapshot or evaluation)");
}

Status decode_reply(std::string_view frame, const Expectations& want, proto::Reply& out) {
  if (Status s = parse(frame, want, out, "Reply"); !s) return s;
  if (Status s = check_header(out.header(), want, HeaderMatch::kAllowWildcards); !s) return s;
  switch (out.body_case()) {
    case proto::Reply::kJoin: {
      const proto::JoinReply& j = out.join();
      if (j.config_hash() != want.config_hash) {
        return reject(RejectReason::kConfigHash,
                      "learner runs config hash " + num(j.config_hash()) + ", this process " +
                          num(want.config_hash) + " (start it with the learner's config)");
      }
      if (!j.has_weights()) {
        return reject(RejectReason::kMalformed, "JoinReply carries no weights");
      }
      Expectations w = want;
      if (w.run_id.empty()) w.run_id = j.run_id();
      return validate_weights(j.weights(), w);
    }
    case proto::Reply::kStatus:
    case proto::Reply::kSnapshot:
    case proto::Reply::kError:
    case proto::Reply::kEvaluation:
      return Status::accepted();
    case proto::Reply::BODY_NOT_SET:
      break;
  }
  return reject(RejectReason::kMalformed,
                "Reply carries no known body (join, status, snapshot, evaluation or error)");
}

proto::Header make_header(const std::string& run_id, std::uint64_t config_hash) {
  proto::Header h;
  h.set_schema_version(kClusterSchemaVersion);
  h.set_run_id(run_id);
  h.set_config_hash(config_hash);
  return h;
}

void encode(const proto::TransitionBatch& m, std::string& out) { encode_frame(m, out); }
void encode(const proto::PolicyWeights& m, std::string& out) { encode_frame(m, out); }
void encode(const proto::Request& m, std::string& out) { encode_frame(m, out); }
void encode(const proto::Reply& m, std::string& out) { encode_frame(m, out); }

// ---- TransitionDecoder -----------------------------------------------------

TransitionDecoder::TransitionDecoder(Expectations want) : want_(std::move(want)) {}

Status TransitionDecoder::decode(std::string_view frame) {
  size_ = 0;
  Status s = decode_batch(frame, want_, batch_);
  if (s) size_ = static_cast<std::size_t>(batch_.reward_size());
  return s;
}

std::span<const float> TransitionDecoder::obs(std::size_t i) const {
  return {batch_.obs().data() + i * want_.obs_dim, want_.obs_dim};
}
std::span<const float> TransitionDecoder::action(std::size_t i) const {
  return {batch_.action().data() + i * want_.act_dim, want_.act_dim};
}
std::span<const float> TransitionDecoder::next_obs(std::size_t i) const {
  return {batch_.next_obs().data() + i * want_.obs_dim, want_.obs_dim};
}

// ---- TransitionBatchBuilder ------------------------------------------------

TransitionBatchBuilder::TransitionBatchBuilder(const proto::Header& header, std::uint32_t actor_id,
                                               std::uint32_t obs_dim, std::uint32_t act_dim,
                                               std::size_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(capacity) {
  if (obs_dim == 0 || act_dim == 0 || capacity == 0) {
    throw std::invalid_argument("TransitionBatchBuilder: obs_dim (" + num(obs_dim) +
                                "), act_dim (" + num(act_dim) + ") and capacity (" + num(capacity) +
                                ") must all be > 0");
  }
  *batch_.mutable_header() = header;
  batch_.set_actor_id(actor_id);
  batch_.set_obs_dim(obs_dim);
  batch_.set_act_dim(act_dim);
  const int c = static_cast<int>(capacity);
  batch_.mutable_obs()->Reserve(c * static_cast<int>(obs_dim));
  batch_.mutable_next_obs()->Reserve(c * static_cast<int>(obs_dim));
  batch_.mutable_action()->Reserve(c * static_cast<int>(act_dim));
  batch_.mutable_reward()->Reserve(c);
  batch_.mutable_terminated()->Reserve(c);
  batch_.mutable_truncated()->Reserve(c);
  batch_.mutable_discount()->Reserve(c);
}

void TransitionBatchBuilder::add(std::span<const float> obs, std::span<const float> action,
                                 float reward, std::span<const float> next_obs, bool terminated,
                                 bool truncated, float discount, std::uint32_t env_steps) {
  if (obs.size() != obs_dim_ || next_obs.size() != obs_dim_ || action.size() != act_dim_) {
    throw std::invalid_argument("TransitionBatchBuilder::add: got obs " + num(obs.size()) +
                                ", next_obs " + num(next_obs.size()) + ", action " +
                                num(action.size()) + " values, expected " + num(obs_dim_) + ", " +
                                num(obs_dim_) + ", " + num(act_dim_));
  }
  if (full()) {
    throw std::invalid_argument("TransitionBatchBuilder::add: batch is full (" + num(capacity_) +
                                " transitions); call finish() first");
  }
  batch_.mutable_obs()->Add(obs.begin(), obs.end());
  batch_.mutable_next_obs()->Add(next_obs.begin(), next_obs.end());
  batch_.mutable_action()->Add(action.begin(), action.end());
  batch_.add_reward(reward);
  batch_.add_terminated(terminated);
  batch_.add_truncated(truncated);
  batch_.add_discount(terminated ? 0.0f : discount);
  ++size_;
  env_steps_ += env_steps;
}

void TransitionBatchBuilder::add_episode(const proto::EpisodeSummary& summary) {
  *batch_.add_episodes() = summary;
}

void TransitionBatchBuilder::clear_payload() {
  // Clear() on repeated fields keeps their capacity: no allocation next batch.
  batch_.mutable_obs()->Clear();
  batch_.mutable_next_obs()->Clear();
  batch_.mutable_action()->Clear();
  batch_.mutable_reward()->Clear();
  batch_.mutable_terminated()->Clear();
  batch_.mutable_truncated()->Clear();
  batch_.mutable_discount()->Clear();
  batch_.mutable_episodes()->Clear();
  size_ = 0;
  env_steps_ = 0;
}

void TransitionBatchBuilder::finish(std::string& out) {
  batch_.set_env_steps(env_steps_);
  encode(batch_, out);
  discard();
}

void TransitionBatchBuilder::discard() {
  clear_payload();
  batch_.set_sequence(batch_.sequence() + 1);
}

// ---- RejectCounter ---------------------------------------------------------

bool RejectCounter::record(RejectReason reason) {
  return counts_[static_cast<std::size_t>(reason)].fetch_add(1, std::memory_order_relaxed) == 0;
}

std::uint64_t RejectCounter::count(RejectReason reason) const {
  return counts_[static_cast<std::size_t>(reason)].load(std::memory_order_relaxed);
}

std::uint64_t RejectCounter::total() const {
  std::uint64_t t = 0;
  for (const auto& c : counts_) t += c.load(std::memory_order_relaxed);
  return t;
}

std::string RejectCounter::summary() const {
  std::string s;
  for (std::size_t i = 0; i < kRejectReasonCount; ++i) {
    const std::uint64_t c = counts_[i].load(std::memory_order_relaxed);
    if (c == 0) continue;
    if (!s.empty()) s += ' ';
    s += reason_label(static_cast<RejectReason>(i));
    s += '=';
    s += num(c);
  }
  return s.empty() ? "none" : s;
}

}  // namespace freefloat::transport
