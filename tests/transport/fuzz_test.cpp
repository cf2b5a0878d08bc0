// The ingest edge under hostile traffic: at least
// 100 000 frames of garbage, damaged and invalid messages, interleaved with
// valid ones. Every hostile frame is refused with the right reason; every
// valid one is accepted; nothing crashes (CI also runs this under ASan/UBSan).
#include "freefloat/common/random.hpp"
#include "freefloat/transport/codec.hpp"

#include "test_frames.hpp"

#include <google/protobuf/stubs/logging.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace freefloat::transport {
namespace {

using testing::test_expectations;
using testing::valid_batch;

struct Variant {
  RejectReason reason;
  std::function<void(proto::TransitionBatch&, common::Rng&)> mutate;
};

std::vector<Variant> invalid_variants(const Expectations& e) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  auto idx = [](common::Rng& r, int size) { return static_cast<int>(r.below(size)); };
  return {
      {RejectReason::kMalformed, [](auto& b, auto&) { b.clear_header(); }},
      {RejectReason::kSchemaVersion,
       [](auto& b, auto& r) {
         b.mutable_header()->set_schema_version(kClusterSchemaVersion + 1 + r.below(1000));
       }},
      {RejectReason::kRunId, [](auto& b, auto&) { b.mutable_header()->set_run_id("run-x"); }},
      {RejectReason::kConfigHash,
       [](auto& b, auto& r) { b.mutable_header()->set_config_hash(r.next_u64() | 1u << 31); }},
      {RejectReason::kShape, [e](auto& b, auto& r) { b.set_obs_dim(e.obs_dim + 1 + r.below(5)); }},
      {RejectReason::kShape, [e](auto& b, auto&) { b.set_act_dim(e.act_dim - 1); }},
      {RejectReason::kInconsistentLengths, [](auto& b, auto&) { b.mutable_obs()->RemoveLast(); }},
      {RejectReason::kInconsistentLengths, [](auto& b, auto&) { b.add_terminated(true); }},
      {RejectReason::kInconsistentLengths, [](auto& b, auto&) { b.mutable_action()->Add(0.f); }},
      {RejectReason::kNonFinite,
       [=](auto& b, auto& r) { b.set_obs(idx(r, b.obs_size()), r.below(2) ? nan : inf); }},
      {RejectReason::kNonFinite,
       [=](auto& b, auto& r) { b.set_next_obs(idx(r, b.next_obs_size()), -inf); }},
      {RejectReason::kNonFinite,
       [=](auto& b, auto& r) { b.set_reward(idx(r, b.reward_size()), nan); }},
      {RejectReason::kNonFinite,
       [=](auto& b, auto& r) { b.set_action(idx(r, b.action_size()), inf); }},
      {RejectReason::kOutOfRange,
       [=](auto& b, auto& r) { b.set_action(idx(r, b.action_size()), 1.5f + r.uniform()); }},
      {RejectReason::kTooLarge,
       [e](auto& b, auto&) {
         // More transitions than allowed, lengths consistent, still under the byte limit.
         for (std::uint32_t i = 0; i <= e.max_transitions; ++i) b.add_reward(0.f);
       }},
  };
}

TEST(IngestFuzz, HundredThousandHostileFramesAreRefusedWithTheRightReason) {
  Expectations e = test_expectations();
  e.max_transitions = 64;
  e.max_frame_bytes = 1 << 16;
  const proto::TransitionBatch good = valid_batch(e, 4);
  const std::string good_frame = encode(good);
  const std::vector<Variant> variants = invalid_variants(e);
  // Pre-encode a few frames per variant so the loop mostly exercises the decoder.
  common::Rng rng(20240607);
  std::vector<std::pair<RejectReason, std::string>> invalid_frames;
  for (const Variant& v : variants) {
    for (int k = 0; k < 8; ++k) {
      proto::TransitionBatch b = good;
      v.mutate(b, rng);
      invalid_frames.emplace_back(v.reason, encode(b));
    }
  }

  TransitionDecoder decoder(e);
  RejectCounter rejects;
  std::array<std::uint64_t, kRejectReasonCount> expected_counts{};
  std::uint64_t accepted = 0, valid_sent = 0, log_lines = 0;
  std::string frame;
  constexpr int kFrames = 120000;
  for (int i = 0; i < kFrames; ++i) {
    const int kind = i % 6;
    std::optional<RejectReason> want;  // nullopt: must be accepted
    switch (kind) {
      case 0: {  // random bytes
        frame.resize(rng.below(2048));
        for (char& c : frame) c = static_cast<char>(rng.below(256));
        want = RejectReason::kMalformed;
        break;
      }
      case 1: {  // truncated valid frame
        frame.assign(good_frame, 0, rng.below(good_frame.size()));
        want = RejectReason::kMalformed;
        break;
      }
      case 2: {  // 1-3 bit flips anywhere
        frame = good_frame;
        const int flips = 1 + static_cast<int>(rng.below(3));
        for (int f = 0; f < flips; ++f) {
          frame[rng.below(frame.size())] ^= static_cast<char>(1u << rng.below(8));
        }
        if (frame == good_frame) continue;  // flips cancelled out
        want = RejectReason::kMalformed;
        break;
      }
      case 3: {  // each invalid variant, well formed and checksummed
        const auto& [reason, bytes] = invalid_frames[rng.below(invalid_frames.size())];
        frame = bytes;
        want = reason;
        break;
      }
      case 4: {  // oversized frame
        frame.assign(e.max_frame_bytes + 1 + rng.below(100), 'x');
        want = RejectReason::kTooLarge;
        break;
      }
      default:  // valid traffic keeps flowing
        frame = good_frame;
        ++valid_sent;
        break;
    }
    const Status s = decoder.decode(frame);
    if (!want) {
      ASSERT_TRUE(s.ok()) << "frame " << i << ": " << s.detail();
      ASSERT_EQ(decoder.size(), 4u);
      ++accepted;
      continue;
    }
    ASSERT_FALSE(s.ok()) << "frame " << i << " (kind " << kind << ") was accepted";
    ASSERT_EQ(s.reason(), *want) << "frame " << i << " (kind " << kind << "): " << s.detail();
    ASSERT_EQ(decoder.size(), 0u);
    ++expected_counts[static_cast<std::size_t>(*want)];
    if (rejects.record(s.reason())) ++log_lines;
  }
  EXPECT_EQ(accepted, valid_sent);
  EXPECT_GE(rejects.total(), 99000u);
  for (std::size_t r = 0; r < kRejectReasonCount; ++r) {
    EXPECT_EQ(rejects.count(static_cast<RejectReason>(r)), expected_counts[r]);
    EXPECT_GT(expected_counts[r], 0u)
        << "reason " << reason_label(static_cast<RejectReason>(r)) << " never exercised";
  }
  EXPECT_EQ(log_lines, kRejectReasonCount);  // one log line per cause
}

// A hostile sender can compute the checksum: mutate the protobuf bytes, then
// re-checksum. Such frames may happen to be valid (a changed float), but the
// decoder must never crash, and whatever it accepts satisfies every invariant.
TEST(IngestFuzz, ChecksummedMutationsNeverBreakTheInvariants) {
  Expectations e = test_expectations();
  e.max_transitions = 64;
  const proto::TransitionBatch good = valid_batch(e, 4);
  std::string body;
  good.SerializeToString(&body);
  common::Rng rng(7);
  proto::TransitionBatch out;
  // Random strings are often invalid UTF-8, which protobuf logs on every parse
  // (Header.run_id is a string): keep the test output readable.
  google::protobuf::LogSilencer quiet;
  int accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string m = body;
    const int edits = 1 + static_cast<int>(rng.below(4));
    for (int k = 0; k < edits; ++k) {
      const std::size_t at = rng.below(m.size());
      switch (rng.below(3)) {
        case 0:
          m[at] = static_cast<char>(rng.below(256));
          break;
        case 1:
          m.erase(at, 1 + rng.below(8));
          break;
        default:
          m.insert(at, 1, static_cast<char>(rng.below(256)));
          break;
      }
      if (m.empty()) m.push_back('x');
    }
    // Parse the mutated bytes as a message and re-encode: a well-formed,
    // checksummed frame whenever the bytes still parse.
    proto::TransitionBatch parsed;
    if (!parsed.ParseFromString(m)) continue;
    const Status s = decode_batch(encode(parsed), e, out);
    if (!s.ok()) continue;
    ++accepted;
    const int n = out.reward_size();
    ASSERT_EQ(out.obs_size(), n * 43);
    ASSERT_EQ(out.next_obs_size(), n * 43);
    ASSERT_EQ(out.action_size(), n * 6);
    ASSERT_EQ(out.terminated_size(), n);
    for (float a : out.action()) ASSERT_TRUE(a >= -1.0f && a <= 1.0f);
    for (float v : out.obs()) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_GT(accepted, 0);  // the test did exercise the accept path
}

}  // namespace
}  // namespace freefloat::transport
