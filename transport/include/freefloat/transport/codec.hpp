// Encoding and edge validation of the cluster's messages (proto/cluster.proto,
// docs/protocol.md).
//
// Everything that arrives from a socket passes through a decoder here before
// any other code looks at it. Decoders never throw on hostile input and never
// crash: they return a Status that is either accepted or rejected with a
// RejectReason (for metrics labels) and a detail message (for the log).
//
//   Expectations want{.run_id = "r1", .config_hash = h, .obs_dim = 43, .act_dim = 6};
//   TransitionDecoder decoder(want);
//   RejectCounter rejects;
//   Status s = decoder.decode(frame_bytes);
//   if (!s) {
//     if (rejects.record(s.reason())) log(s.detail());   // once per cause
//   } else {
//     for (std::size_t i = 0; i < decoder.size(); ++i) replay.add(decoder.obs(i), ...);
//   }
//
// The actor side builds batches with TransitionBatchBuilder, which reuses its
// buffers (no allocation per transition once the first batch has been built).
#pragma once

#include "freefloat/proto/cluster.pb.h"

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace freefloat::transport {

// Schema version of proto/cluster.proto written into every Header. Bumped on
// every incompatible change (docs/protocol.md, "Versioning").
// 2: TransitionBatch.discount (per-transition bootstrap discount) is required.
inline constexpr std::uint32_t kClusterSchemaVersion = 2;

// Why a frame was refused. The label is the value of the `reason` label of
// freefloat_*_rejected_total metrics.
enum class RejectReason : std::uint8_t {
  kMalformed,            // "malformed": bad checksum trailer (truncated, corrupted, not ours),
                         // not a parseable message, or a required part is missing
  kSchemaVersion,        // "schema_version": Header.schema_version differs
  kRunId,                // "run_id": Header.run_id differs
  kConfigHash,           // "config_hash": Header.config_hash (or JoinRequest's) differs
  kShape,                // "shape": obs_dim / act_dim differ from the learner's
  kInconsistentLengths,  // "lengths": array lengths do not match N and the dims
  kNonFinite,            // "non_finite": a NaN or Inf value
  kOutOfRange,           // "out_of_range": an action outside [-1, 1], or a bad enum value
  kTooLarge,             // "too_large": frame bytes or transition count above the limit
};
inline constexpr std::size_t kRejectReasonCount = 9;

// Stable lower-case label ("malformed", "schema_version", ...), see above.
std::string_view reason_label(RejectReason reason);

// Result of a validation: accepted, or rejected with a reason and a message
// that names the value found and the value expected. Expected-style: test it
// with `if (status)` / ok(), then read reason() and detail() when rejected.
class Status {
 public:
  static Status accepted() { return Status(); }
  static Status rejected(RejectReason reason, std::string detail) {
    return Status(reason, std::move(detail));
  }
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  RejectReason reason() const { return reason_; }  // meaningful only when !ok()
  const std::string& detail() const { return detail_; }

 private:
  Status() = default;
  Status(RejectReason r, std::string d) : ok_(false), reason_(r), detail_(std::move(d)) {}
  bool ok_ = true;
  RejectReason reason_ = RejectReason::kMalformed;
  std::string detail_;
};

// What a receiver accepts. run_id, config_hash and the dims come from the
// learner's resolved config.
// Actor ids run 0 .. kMaxActorId (`freefloat actor --id`, --fleet-size up to
// kMaxActorId + 1).
inline constexpr std::uint32_t kMaxActorId = 4095;

// Actors send at most this many transitions per batch (`freefloat actor
// --batch`; the default is 64).
inline constexpr std::uint32_t kMaxBatchTransitions = 4096;

struct Expectations {
  std::uint32_t schema_version = kClusterSchemaVersion;
  std::string run_id;
  std::uint64_t config_hash = 0;
  std::uint32_t obs_dim = 0;
  std::uint32_t act_dim = 0;
  // Frames larger than this are refused before parsing (bounds memory use).
  std::size_t max_frame_bytes = std::size_t{64} << 20;
  // Transitions per batch, and episode summaries per batch.
  std::uint32_t max_transitions = 65536;
  // Largest |value| accepted in a batch's rewards and observations. Finite
  // but absurd values (1e38) would still wreck the critic (squared TD
  // errors overflow); the real ones stay far below (a joint turning at
  // 10^4 rad/s is a physics divergence the env cuts short first).
  float max_abs_reward = 1e6f;
  float max_abs_observation = 1e6f;
  // Largest actor id accepted in a batch: the learner keeps a table entry,
  // metric series and a log line per id, so ids are bounded (actor --id).
  std::uint32_t max_actor_id = kMaxActorId;
  // Largest env steps a batch may claim per transition: one transition
  // stands for at most one held decision, of at most the longest decision
  // interval (policy::kMaxDecisionInterval). The learner's rate limiter
  // counts these steps, so a larger claim would buy an actor updates.
  std::uint32_t max_env_steps_per_transition = 1000;
};

// An upper bound of the encoded size of a legal TransitionBatch of
// `transitions` transitions (and as many episode summaries) for want's
// obs_dim, act_dim and run_id. The learner refuses frames above twice this
// and has libzmq close the connection of a peer that sends one.
std::size_t largest_batch_frame_bytes(const Expectations& want, std::uint32_t transitions);

// Header checks. Strict: every field must equal the expectation (transitions,
// weights). Requests use wildcards: an empty run_id or a zero config_hash
// means "any" so that tools (`freefloat status`) can ask without knowing them.
enum class HeaderMatch { kStrict, kAllowWildcards };
Status check_header(const proto::Header& header, const Expectations& want, HeaderMatch match);

// Full validation of messages already parsed (also used by the decoders).
Status validate_batch(const proto::TransitionBatch& batch, const Expectations& want);
// Shape of the policy inside: first layer takes obs_dim inputs, last gives
// act_dim outputs, layers chain, sizes match, all values finite. (The policy
// module's validate_snapshot checks the rest when the actor loads it.)
Status validate_weights(const proto::PolicyWeights& weights, const Expectations& want);

// Parse + validate in one step, into a caller-owned message (reused between
// calls, so steady-state decoding does not allocate once capacities settle).
Status decode_batch(std::string_view frame, const Expectations& want, proto::TransitionBatch& out);
Status decode_weights(std::string_view frame, const Expectations& want, proto::PolicyWeights& out);
// Requests: header with wildcards, a body must be set; a JoinRequest must
// match obs/act dims (kShape) and config hash (kConfigHash).
Status decode_request(std::string_view frame, const Expectations& want, proto::Request& out);
// Replies: strict schema version; run id / config hash with wildcards (an
// actor learns the run id from its first JoinReply); a body must be set.
Status decode_reply(std::string_view frame, const Expectations& want, proto::Reply& out);

// A Header for messages of this build and run.
proto::Header make_header(const std::string& run_id, std::uint64_t config_hash);

// Frame encoding: the message's bytes followed by field 15 (crc32c) holding
// the CRC-32C of all bytes before it (docs/protocol.md, "Frames"). Writes into
// `out`, reusing its capacity. Throws std::runtime_error only if the message
// cannot be serialised (over 2 GiB).
void encode(const proto::TransitionBatch& message, std::string& out);
void encode(const proto::PolicyWeights& message, std::string& out);
void encode(const proto::Request& message, std::string& out);
void encode(const proto::Reply& message, std::string& out);
template <class Message>
std::string encode(const Message& message) {
  std::string out;
  encode(message, out);
  return out;
}

// Size of the checksum trailer every frame ends with (tag byte + 4 bytes).
inline constexpr std::size_t kFrameTrailerBytes = 5;

// Learner side: decodes TransitionBatch frames into one reused message and
// gives per-transition views into it.
class TransitionDecoder {
 public:
  explicit TransitionDecoder(Expectations want);

  // On rejection the previous batch is gone and size() is 0.
  Status decode(std::string_view frame);

  const proto::TransitionBatch& batch() const { return batch_; }
  const Expectations& expectations() const { return want_; }
  std::size_t size() const { return size_; }  // transitions in the last accepted batch
  std::span<const float> obs(std::size_t i) const;
  std::span<const float> action(std::size_t i) const;
  std::span<const float> next_obs(std::size_t i) const;
  float reward(std::size_t i) const { return batch_.reward(static_cast<int>(i)); }
  bool terminated(std::size_t i) const { return batch_.terminated(static_cast<int>(i)); }
  bool truncated(std::size_t i) const { return batch_.truncated(static_cast<int>(i)); }
  // Bootstrap discount of transition i (gamma^m; 0 when terminated).
  float discount(std::size_t i) const {
    return terminated(i) ? 0.0f : batch_.discount(static_cast<int>(i));
  }

 private:
  Expectations want_;
  proto::TransitionBatch batch_;
  std::size_t size_ = 0;
};

// Actor side: accumulates transitions and serialises them as one batch.
// The sequence number increments on every finish(), starting at 0.
class TransitionBatchBuilder {
 public:
  // Throws std::invalid_argument if a dim is 0 or capacity is 0.
  TransitionBatchBuilder(const proto::Header& header, std::uint32_t actor_id, std::uint32_t obs_dim,
                         std::uint32_t act_dim, std::size_t capacity);

  // `discount` multiplies the bootstrapped value of next_obs (gamma^m of an
  // m-step return; 0 for a terminal next_obs). Throws std::invalid_argument
  // (naming the sizes) if a span has the wrong length or the batch is
  // already full(). `env_steps`: the control steps the transition stands
  // for, added to the batch's env_steps: 1, up to the decision interval for
  // a held decision (actors/collector.hpp), 0 for a hindsight-relabelled
  // copy (sent like any transition but not an env step of its own).
  void add(std::span<const float> obs, std::span<const float> action, float reward,
           std::span<const float> next_obs, bool terminated, bool truncated, float discount,
           std::uint32_t env_steps = 1);
  void add_episode(const proto::EpisodeSummary& summary);
  void set_policy_version(std::uint64_t version) { batch_.set_policy_version(version); }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  bool full() const { return size_ >= capacity_; }
  std::uint64_t next_sequence() const { return batch_.sequence(); }

  // Serialises the batch into `out` (reusing its capacity), then empties the
  // builder for the next batch and advances the sequence number.
  void finish(std::string& out);
  // Advances the sequence number without sending (a batch dropped locally),
  // so the learner sees the gap.
  void discard();

 private:
  void clear_payload();
  proto::TransitionBatch batch_;
  std::uint32_t obs_dim_;
  std::uint32_t act_dim_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  std::size_t env_steps_ = 0;
};

// Counts rejections by reason (thread-safe) and says when to log: record()
// returns true only for the first rejection of each reason, so a flood of bad
// frames gives one log line per cause, while the counts (for metrics and
// periodic summaries) keep growing.
class RejectCounter {
 public:
  bool record(RejectReason reason);
  std::uint64_t count(RejectReason reason) const;
  std::uint64_t total() const;
  // "malformed=3 non_finite=1" (reasons with a zero count omitted); "none" if empty.
  std::string summary() const;

 private:
  std::array<std::atomic<std::uint64_t>, kRejectReasonCount> counts_{};
};

}  // namespace freefloat::transport
