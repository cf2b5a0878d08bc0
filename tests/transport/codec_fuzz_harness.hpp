// What the codec fuzz target (fuzz/codec_fuzz.cpp) does with each input, and
// the valid frames its corpus starts from, shared with the test that replays
// the committed corpus (fuzz_corpus_test.cpp) in every build.
//
//   CodecFuzzHarness h;
//   unsigned kinds = h.decode(bytes);   // FrameKind bits of the decoders that took it
//   for (const SeedFrame& seed : codec_seed_frames()) ...
#pragma once

#include "freefloat/transport/codec.hpp"

#include "test_frames.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::transport::testing {

// Small dims so mutations reach every part of a frame.
inline Expectations fuzz_expectations() {
  Expectations e = test_expectations();
  e.obs_dim = 5;
  e.act_dim = 2;
  e.max_frame_bytes = 1 << 16;
  e.max_transitions = 64;
  return e;
}

// CRC-32C (Castagnoli), bitwise: the checksum of docs/protocol.md "Frames",
// written independently of the codec's own.
inline std::uint32_t reference_crc32c(std::string_view bytes) {
  std::uint32_t crc = 0xffffffffu;
  for (unsigned char byte : bytes) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0x82f63b78u & (0u - (crc & 1u)));
  }
  return ~crc;
}

// `body` with a valid checksum trailer (field 15, fixed32: tag 0x7d, then the
// CRC-32C of the body, little-endian).
inline std::string with_trailer(std::string_view body) {
  std::string frame(body);
  const std::uint32_t crc = reference_crc32c(body);
  frame.push_back(static_cast<char>(0x7d));
  for (int k = 0; k < 4; ++k) frame.push_back(static_cast<char>((crc >> (8 * k)) & 0xffu));
  return frame;
}

// Which decoders accepted a frame (CodecFuzzHarness::decode_frame).
enum FrameKind : unsigned {
  kBatchFrame = 1,
  kWeightsFrame = 2,
  kRequestFrame = 4,
  kReplyFrame = 8
};

class CodecFuzzHarness {
 public:
  // The bytes as a frame, and as the body of a frame with a valid checksum
  // (so mutations reach the parser and the validation behind it, not just
  // the checksum). Returns the FrameKind bits of the decoders that accepted
  // either.
  unsigned decode(std::string_view input) {
    return decode_frame(input) | decode_frame(with_trailer(input));
  }

  // Every decoder on the same bytes; none may crash, leak or read out of
  // bounds on anything. Protobuf frames carry no type of their own, so one
  // can be valid as two kinds (a PolicyWeights frame parses as a status
  // Request: its field 3 is an empty StatusRequest there); each socket
  // carries one kind, so that is harmless. An accepted batch has every
  // transition read back.
  unsigned decode_frame(std::string_view frame) {
    unsigned accepted = 0;
    if (batches_.decode(frame)) {
      accepted |= kBatchFrame;
      float sum = 0.0f;
      for (std::size_t i = 0; i < batches_.size(); ++i) {
        for (float x : batches_.obs(i)) sum += x;
        for (float x : batches_.action(i)) sum += x;
        for (float x : batches_.next_obs(i)) sum += x;
        sum += batches_.reward(i) + batches_.discount(i);
      }
      checksum_ += sum;
    }
    if (decode_weights(frame, want_, weights_)) accepted |= kWeightsFrame;
    if (decode_request(frame, want_, request_)) accepted |= kRequestFrame;
    if (decode_reply(frame, want_, reply_)) accepted |= kReplyFrame;
    return accepted;
  }

 private:
  Expectations want_ = fuzz_expectations();
  TransitionDecoder batches_{want_};
  proto::PolicyWeights weights_;
  proto::Request request_;
  proto::Reply reply_;
  float checksum_ = 0.0f;  // keeps the reads from being optimised away
};

struct SeedFrame {
  std::string name;   // its file name in the corpus
  std::string bytes;  // a frame, or a body ("-body": the harness adds the trailer)
  FrameKind kind;
};

// One valid frame of each kind the learner and its clients exchange, and
// the same messages as bodies, for mutations below the checksum.
inline std::vector<SeedFrame> codec_seed_frames() {
  const Expectations e = fuzz_expectations();
  std::vector<SeedFrame> seeds;
  seeds.push_back({"seed-batch", encode(valid_batch(e, 4)), kBatchFrame});
  seeds.push_back({"seed-weights", encode(valid_weights(e)), kWeightsFrame});
  proto::Request join;
  *join.mutable_header() = make_header(e.run_id, e.config_hash);
  join.mutable_join()->set_actor_id(2);
  join.mutable_join()->set_obs_dim(e.obs_dim);
  join.mutable_join()->set_act_dim(e.act_dim);
  join.mutable_join()->set_config_hash(e.config_hash);
  seeds.push_back({"seed-join-request", encode(join), kRequestFrame});
  proto::Request status;
  *status.mutable_header() = make_header("", 0);
  status.mutable_status();
  seeds.push_back({"seed-status-request", encode(status), kRequestFrame});
  proto::Reply reply;
  *reply.mutable_header() = make_header(e.run_id, e.config_hash);
  reply.mutable_status()->set_env_steps(1000);
  reply.mutable_status()->set_weights_version(7);
  seeds.push_back({"seed-status-reply", encode(reply), kReplyFrame});
  proto::Reply error;
  *error.mutable_header() = make_header(e.run_id, e.config_hash);
  error.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
  error.mutable_error()->set_message("snapshot version 9 not found");
  seeds.push_back({"seed-error-reply", encode(error), kReplyFrame});
  const std::size_t frames = seeds.size();
  for (std::size_t i = 0; i < frames; ++i) {
    const SeedFrame frame = seeds[i];
    seeds.push_back({frame.name + "-body",
                     frame.bytes.substr(0, frame.bytes.size() - kFrameTrailerBytes), frame.kind});
  }
  return seeds;
}

}  // namespace freefloat::transport::testing
