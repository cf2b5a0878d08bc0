// The integrity layer of every freefloat file that must not be half-read:
// policy snapshots (proto/snapshot.proto) and learner checkpoints
// (proto/checkpoint.proto). Both wrap their payload in an envelope message
// with the fields magic (1), format_version (2), payload_size (3),
// payload_sha256 (4) and payload (5); these helpers fill and check the
// integrity part for any such message type, and each reader keeps its own
// wording for what is wrong (docs/policy.md, docs/operations.md).
//
//   proto::SnapshotEnvelope e;
//   common::seal(e, "freefloat.policy-snapshot", 1, std::move(payload));
//   switch (common::check_seal(e)) { case common::SealCheck::kTruncated: ... }
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

namespace freefloat::common {

// SHA-256 (FIPS 180-4) of bytes: 32 raw bytes. Written here so no crypto
// library is needed.
std::string sha256(std::string_view bytes);
// Lower-case hexadecimal of raw bytes ("e3b0c442...").
std::string to_hex(std::string_view bytes);

template <typename Envelope>
void seal(Envelope& envelope, std::string_view magic, std::uint32_t format_version,
          std::string payload) {
  envelope.set_magic(std::string(magic));
  envelope.set_format_version(format_version);
  envelope.set_payload_size(payload.size());
  envelope.set_payload_sha256(sha256(payload));
  envelope.set_payload(std::move(payload));
}

enum class SealCheck {
  kIntact,     // the payload has the recorded size and SHA-256
  kTruncated,  // fewer (or more) payload bytes than recorded: cut short
  kModified,   // the right size but another SHA-256: changed after writing
};

template <typename Envelope>
SealCheck check_seal(const Envelope& envelope) {
  if (envelope.payload().size() != envelope.payload_size()) return SealCheck::kTruncated;
  if (sha256(envelope.payload()) != envelope.payload_sha256()) return SealCheck::kModified;
  return SealCheck::kIntact;
}

}  // namespace freefloat::common
