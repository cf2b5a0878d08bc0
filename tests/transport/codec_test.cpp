#include "freefloat/transport/codec.hpp"

#include "test_frames.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace freefloat::transport {
namespace {

using testing::test_expectations;
using testing::valid_batch;
using testing::valid_weights;

Status decode(const proto::TransitionBatch& b, const Expectations& e) {
  proto::TransitionBatch out;
  return decode_batch(encode(b), e, out);
}

void expect_rejected(const Status& s, RejectReason r) {
  ASSERT_FALSE(s.ok()) << "expected rejection as " << reason_label(r);
  EXPECT_EQ(s.reason(), r) << "got " << reason_label(s.reason()) << ": " << s.detail();
  EXPECT_FALSE(s.detail().empty());
}

TEST(Codec, BuilderRoundTripThroughDecoder) {
  const Expectations e = test_expectations();
  TransitionBatchBuilder builder(make_header(e.run_id, e.config_hash), 9, e.obs_dim, e.act_dim, 2);
  std::vector<float> obs(43, 0.25f), next(43, -0.5f), act{0.1f, -0.2f, 0.3f, -0.4f, 0.5f, -1.0f};
  builder.add(obs, act, 1.5f, next, false, true, 0.9801f);
  obs[42] = 7.0f;
  builder.add(obs, act, -2.0f, next, true, false, 0.5f);
  EXPECT_TRUE(builder.full());
  builder.set_policy_version(4);
  std::string frame;
  builder.finish(frame);
  EXPECT_EQ(builder.size(), 0u);
  EXPECT_EQ(builder.next_sequence(), 1u);

  TransitionDecoder decoder(e);
  const Status s = decoder.decode(frame);
  ASSERT_TRUE(s.ok()) << s.detail();
  ASSERT_EQ(decoder.size(), 2u);
  EXPECT_EQ(decoder.batch().actor_id(), 9u);
  EXPECT_EQ(decoder.batch().sequence(), 0u);
  EXPECT_EQ(decoder.batch().policy_version(), 4u);
  EXPECT_EQ(decoder.batch().env_steps(), 2u);
  EXPECT_EQ(decoder.obs(1).size(), 43u);
  EXPECT_FLOAT_EQ(decoder.obs(0)[42], 0.25f);
  EXPECT_FLOAT_EQ(decoder.obs(1)[42], 7.0f);
  EXPECT_FLOAT_EQ(decoder.next_obs(1)[0], -0.5f);
  EXPECT_FLOAT_EQ(decoder.action(1)[5], -1.0f);
  EXPECT_FLOAT_EQ(decoder.reward(0), 1.5f);
  EXPECT_TRUE(decoder.truncated(0));
  EXPECT_FALSE(decoder.terminated(0));
  EXPECT_TRUE(decoder.terminated(1));
  // The n-step discount travels per transition (a short tail's gamma^m), and
  // a terminal transition never bootstraps whatever the sender passed.
  EXPECT_FLOAT_EQ(decoder.discount(0), 0.9801f);
  EXPECT_FLOAT_EQ(decoder.discount(1), 0.0f);

  // The builder is reusable and the sequence advances.
  builder.add(obs, act, 0.0f, next, false, false, 0.99f);
  builder.finish(frame);
  ASSERT_TRUE(decoder.decode(frame).ok());
  EXPECT_EQ(decoder.batch().sequence(), 1u);
  EXPECT_EQ(decoder.size(), 1u);
  builder.discard();
  EXPECT_EQ(builder.next_sequence(), 3u);
}

TEST(Codec, BuilderRefusesWrongSizesAndOverflow) {
  const Expectations e = test_expectations();
  EXPECT_THROW(TransitionBatchBuilder(make_header("r", 1), 0, 0, 6, 4), std::invalid_argument);
  TransitionBatchBuilder builder(make_header("r", 1), 0, 43, 6, 1);
  std::vector<float> obs(43), act(6), short_obs(42);
  EXPECT_THROW(builder.add(short_obs, act, 0, obs, false, false, 0.99f), std::invalid_argument);
  EXPECT_THROW(builder.add(obs, short_obs, 0, obs, false, false, 0.99f), std::invalid_argument);
  builder.add(obs, act, 0, obs, false, false, 0.99f);
  EXPECT_THROW(builder.add(obs, act, 0, obs, false, false, 0.99f), std::invalid_argument);
}

TEST(Codec, EachInvalidBatchVariantHasItsReason) {
  const Expectations e = test_expectations();
  const proto::TransitionBatch good = valid_batch(e, 5);
  ASSERT_TRUE(decode(good, e).ok()) << decode(good, e).detail();

  auto variant = [&](auto&& mutate) {
    proto::TransitionBatch b = good;
    mutate(b);
    return decode(b, e);
  };
  expect_rejected(variant([](auto& b) { b.clear_header(); }), RejectReason::kMalformed);
  expect_rejected(
      variant([](auto& b) { b.mutable_header()->set_schema_version(kClusterSchemaVersion + 1); }),
      RejectReason::kSchemaVersion);
  expect_rejected(variant([](auto& b) { b.mutable_header()->set_run_id("run-8"); }),
                  RejectReason::kRunId);
  expect_rejected(variant([](auto& b) { b.mutable_header()->set_run_id(""); }),
                  RejectReason::kRunId);
  expect_rejected(variant([](auto& b) { b.mutable_header()->set_config_hash(1); }),
                  RejectReason::kConfigHash);
  expect_rejected(variant([](auto& b) { b.set_obs_dim(42); }), RejectReason::kShape);
  expect_rejected(variant([](auto& b) { b.set_act_dim(7); }), RejectReason::kShape);
  expect_rejected(variant([](auto& b) { b.mutable_obs()->RemoveLast(); }),
                  RejectReason::kInconsistentLengths);
  expect_rejected(variant([](auto& b) { b.mutable_next_obs()->Add(1.0f); }),
                  RejectReason::kInconsistentLengths);
  expect_rejected(variant([](auto& b) { b.mutable_action()->RemoveLast(); }),
                  RejectReason::kInconsistentLengths);
  expect_rejected(variant([](auto& b) { b.mutable_truncated()->RemoveLast(); }),
                  RejectReason::kInconsistentLengths);
  expect_rejected(variant([](auto& b) { b.add_reward(0.0f); }), RejectReason::kInconsistentLengths);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  expect_rejected(variant([&](auto& b) { b.set_obs(17, nan); }), RejectReason::kNonFinite);
  expect_rejected(variant([&](auto& b) { b.set_next_obs(0, -inf); }), RejectReason::kNonFinite);
  expect_rejected(variant([&](auto& b) { b.set_reward(4, inf); }), RejectReason::kNonFinite);
  expect_rejected(variant([&](auto& b) { b.set_action(2, nan); }), RejectReason::kNonFinite);
  expect_rejected(variant([&](auto& b) { b.mutable_episodes(0)->set_min_distance_m(nan); }),
                  RejectReason::kNonFinite);
  expect_rejected(variant([&](auto& b) { b.set_action(3, 1.0001f); }), RejectReason::kOutOfRange);
  // Actor ids are bounded (the learner keeps per-id state and metrics).
  expect_rejected(variant([&](auto& b) { b.set_actor_id(kMaxActorId + 1); }),
                  RejectReason::kOutOfRange);
  {
    proto::TransitionBatch b = good;
    b.set_actor_id(kMaxActorId);
    proto::TransitionBatch decoded;
    EXPECT_TRUE(decode_batch(encode(b), e, decoded));
  }
  // Finite but absurd: rewards and observations beyond +-1e6 (the defaults).
  expect_rejected(variant([&](auto& b) { b.set_reward(1, 1e38f); }), RejectReason::kOutOfRange);
  expect_rejected(variant([&](auto& b) { b.set_reward(1, -2e6f); }), RejectReason::kOutOfRange);
  expect_rejected(variant([&](auto& b) { b.set_obs(3, 3e6f); }), RejectReason::kOutOfRange);
  expect_rejected(variant([&](auto& b) { b.set_next_obs(5, -1e30f); }), RejectReason::kOutOfRange);
  {
    proto::TransitionBatch b = good;
    b.set_reward(1, 1e38f);
    proto::TransitionBatch decoded;
    const Status s = decode_batch(encode(b), e, decoded);
    EXPECT_NE(s.detail().find("reward beyond +-1e+06"), std::string::npos) << s.detail();
  }
  // At the bound and just inside it: accepted.
  {
    proto::TransitionBatch b = good;
    b.set_reward(1, -1e6f);
    b.set_obs(3, 9.99e5f);
    proto::TransitionBatch decoded;
    EXPECT_TRUE(decode_batch(encode(b), e, decoded));
  }

  Expectations small = e;
  small.max_transitions = 4;
  proto::TransitionBatch out;
  expect_rejected(decode_batch(encode(good), small, out), RejectReason::kTooLarge);
  small = e;
  small.max_frame_bytes = 100;
  expect_rejected(decode_batch(encode(good), small, out), RejectReason::kTooLarge);
}

TEST(Codec, DamagedFramesAreMalformed) {
  const Expectations e = test_expectations();
  const std::string frame = encode(valid_batch(e, 3));
  proto::TransitionBatch out;
  expect_rejected(decode_batch("", e, out), RejectReason::kMalformed);
  expect_rejected(decode_batch("hello world", e, out), RejectReason::kMalformed);
  expect_rejected(decode_batch(std::string_view(frame).substr(0, frame.size() - 1), e, out),
                  RejectReason::kMalformed);
  std::string flipped = frame;
  flipped[frame.size() / 2] ^= 0x10;
  expect_rejected(decode_batch(flipped, e, out), RejectReason::kMalformed);
  EXPECT_TRUE(decode_batch(frame, e, out).ok());
}

TEST(Codec, ReencodingADecodedMessageGivesTheSameFrame) {
  const Expectations e = test_expectations();
  const std::string frame = encode(valid_batch(e, 3));
  proto::TransitionBatch out;
  ASSERT_TRUE(decode_batch(frame, e, out).ok());
  out.set_crc32c(0xdeadbeef);  // as if parsed with its trailer
  EXPECT_EQ(encode(out), frame);
}

TEST(Codec, WeightsValidation) {
  const Expectations e = test_expectations();
  const proto::PolicyWeights good = valid_weights(e);
  proto::PolicyWeights out;
  ASSERT_TRUE(decode_weights(encode(good), e, out).ok())
      << decode_weights(encode(good), e, out).detail();
  EXPECT_EQ(out.version(), 5u);
  auto variant = [&](auto&& mutate) {
    proto::PolicyWeights w = good;
    mutate(w);
    return decode_weights(encode(w), e, out);
  };
  expect_rejected(variant([](auto& w) { w.mutable_policy()->clear_layers(); }),
                  RejectReason::kMalformed);
  expect_rejected(variant([](auto& w) { w.mutable_header()->set_config_hash(0); }),
                  RejectReason::kConfigHash);
  expect_rejected(variant([](auto& w) { w.mutable_policy()->mutable_layers(0)->set_inputs(42); }),
                  RejectReason::kShape);
  expect_rejected(variant([](auto& w) { w.mutable_policy()->mutable_layers(1)->set_inputs(9); }),
                  RejectReason::kInconsistentLengths);
  expect_rejected(
      variant([](auto& w) { w.mutable_policy()->mutable_layers(1)->mutable_bias()->RemoveLast(); }),
      RejectReason::kInconsistentLengths);
  expect_rejected(variant([](auto& w) {
                    w.mutable_policy()->mutable_layers(0)->set_weight(
                        3, std::numeric_limits<float>::quiet_NaN());
                  }),
                  RejectReason::kNonFinite);
  expect_rejected(
      variant([](auto& w) {
        w.mutable_policy()->mutable_layers(0)->set_activation(static_cast<proto::Activation>(77));
      }),
      RejectReason::kOutOfRange);
  expect_rejected(variant([](auto& w) {
                    w.mutable_policy()->mutable_normalizer()->mutable_mean()->RemoveLast();
                  }),
                  RejectReason::kInconsistentLengths);
}

// The ingest window's acks (PolicyWeights.ingested) survive the wire with
// the crc32c trailer still last, and a frame without them (an older learner)
// decodes to none.
TEST(Codec, WeightsCarryTheIngestAcksAndOlderFramesHaveNone) {
  const Expectations e = test_expectations();
  proto::PolicyWeights w = valid_weights(e);
  proto::PolicyWeights out;
  ASSERT_TRUE(decode_weights(encode(w), e, out).ok());
  EXPECT_EQ(out.ingested_size(), 0);
  for (std::uint32_t id : {0u, 7u}) {
    proto::IngestAck* a = w.add_ingested();
    a->set_actor_id(id);
    a->set_next_sequence(1000 + id);
  }
  const std::string frame = encode(w);
  ASSERT_TRUE(decode_weights(frame, e, out).ok());
  ASSERT_EQ(out.ingested_size(), 2);
  EXPECT_EQ(out.ingested(1).actor_id(), 7u);
  EXPECT_EQ(out.ingested(1).next_sequence(), 1007u);
  std::string flipped = frame;
  flipped[frame.size() - 8] ^= 0x01;  // inside the acks, before the trailer
  EXPECT_FALSE(decode_weights(flipped, e, out).ok());
}

TEST(Codec, RequestsAllowWildcardHeadersButCheckJoins) {
  const Expectations e = test_expectations();
  proto::Request req;
  proto::Request out;
  *req.mutable_header() = make_header("", 0);  // a tool that knows neither
  req.mutable_status();
  EXPECT_TRUE(decode_request(encode(req), e, out).ok());
  EXPECT_EQ(out.body_case(), proto::Request::kStatus);

  req.mutable_header()->set_run_id("other-run");
  expect_rejected(decode_request(encode(req), e, out), RejectReason::kRunId);
  req.mutable_header()->set_run_id("");
  req.mutable_header()->set_schema_version(0);
  expect_rejected(decode_request(encode(req), e, out), RejectReason::kSchemaVersion);
  req.mutable_header()->set_schema_version(kClusterSchemaVersion);

  req.clear_body();
  expect_rejected(decode_request(encode(req), e, out), RejectReason::kMalformed);

  proto::JoinRequest* join = req.mutable_join();
  join->set_actor_id(4);
  join->set_obs_dim(43);
  join->set_act_dim(6);
  join->set_config_hash(e.config_hash);
  EXPECT_TRUE(decode_request(encode(req), e, out).ok());
  join->set_obs_dim(32);
  expect_rejected(decode_request(encode(req), e, out), RejectReason::kShape);
  join->set_obs_dim(43);
  join->set_config_hash(e.config_hash + 1);
  expect_rejected(decode_request(encode(req), e, out), RejectReason::kConfigHash);
}

TEST(Codec, JoinReplyWeightsAreValidatedWithTheRunIdLearnedFromTheReply) {
  Expectations actor = test_expectations();
  actor.run_id.clear();  // an actor learns the run id from its join reply
  proto::Reply reply;
  *reply.mutable_header() = make_header("run-7", actor.config_hash);
  proto::JoinReply* j = reply.mutable_join();
  j->set_run_id("run-7");
  j->set_config_hash(actor.config_hash);
  *j->mutable_weights() = valid_weights(test_expectations());
  proto::Reply out;
  ASSERT_TRUE(decode_reply(encode(reply), actor, out).ok())
      << decode_reply(encode(reply), actor, out).detail();
  j->set_run_id("run-8");
  expect_rejected(decode_reply(encode(reply), actor, out), RejectReason::kRunId);
  j->set_run_id("run-7");
  j->set_config_hash(99);
  expect_rejected(decode_reply(encode(reply), actor, out), RejectReason::kConfigHash);

  proto::Reply err;
  *err.mutable_header() = make_header("run-7", actor.config_hash);
  err.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
  EXPECT_TRUE(decode_reply(encode(err), actor, out).ok());
  EXPECT_EQ(out.error().code(), proto::ERROR_NOT_FOUND);
}

TEST(RejectCounter, SaysToLogOncePerCauseAndCountsAll) {
  RejectCounter c;
  EXPECT_TRUE(c.record(RejectReason::kNonFinite));
  EXPECT_FALSE(c.record(RejectReason::kNonFinite));
  EXPECT_TRUE(c.record(RejectReason::kMalformed));
  EXPECT_FALSE(c.record(RejectReason::kNonFinite));
  EXPECT_EQ(c.count(RejectReason::kNonFinite), 3u);
  EXPECT_EQ(c.count(RejectReason::kMalformed), 1u);
  EXPECT_EQ(c.count(RejectReason::kShape), 0u);
  EXPECT_EQ(c.total(), 4u);
  EXPECT_EQ(c.summary(), "malformed=1 non_finite=3");
  EXPECT_EQ(RejectCounter().summary(), "none");
}

TEST(RejectCounter, ExactlyOneLogLineUnderConcurrency) {
  RejectCounter c;
  std::atomic<int> log_lines{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) {
        if (c.record(RejectReason::kTooLarge)) ++log_lines;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(log_lines.load(), 1);
  EXPECT_EQ(c.count(RejectReason::kTooLarge), 40000u);
}

TEST(RejectReason, LabelsAreDistinctPrometheusLabelValues) {
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < kRejectReasonCount; ++i) {
    labels.emplace_back(reason_label(static_cast<RejectReason>(i)));
    for (char ch : labels.back()) EXPECT_TRUE((ch >= 'a' && ch <= 'z') || ch == '_');
  }
  std::sort(labels.begin(), labels.end());
  EXPECT_EQ(std::unique(labels.begin(), labels.end()), labels.end());
}

TEST(Codec, DiscountIsRequiredFiniteAndInUnitRange) {
  const Expectations e = test_expectations();
  TransitionBatchBuilder builder(make_header(e.run_id, e.config_hash), 1, e.obs_dim, e.act_dim, 1);
  std::vector<float> obs(e.obs_dim, 0.0f), act(e.act_dim, 0.0f);
  builder.add(obs, act, 0.0f, obs, false, false, 0.97f);
  std::string frame;
  builder.finish(frame);
  proto::TransitionBatch batch;
  ASSERT_TRUE(decode_batch(frame, e, batch).ok());
  const auto reason_with = [&](auto mutate) {
    proto::TransitionBatch b = batch;
    b.set_crc32c(0);
    mutate(b);
    const Status s = decode_batch(encode(b), e, b);
    return s.ok() ? std::string("accepted") : std::string(reason_label(s.reason()));
  };
  EXPECT_EQ(reason_with([](auto& b) { b.clear_discount(); }), "lengths");
  EXPECT_EQ(reason_with([](auto& b) { b.set_discount(0, NAN); }), "non_finite");
  EXPECT_EQ(reason_with([](auto& b) { b.set_discount(0, 1.5f); }), "out_of_range");
  EXPECT_EQ(reason_with([](auto& b) { b.set_discount(0, -0.1f); }), "out_of_range");
  EXPECT_EQ(reason_with([](auto& b) { b.set_discount(0, 1.0f); }), "accepted");
}

// A transition stands for 1 control step, up to the decision interval for a
// held decision, 0 for a relabelled copy; a batch claiming more than the
// longest decision interval per transition would buy its actor updates.
TEST(Codec, EnvStepsAddUpPerTransitionAndAreBoundedByTheLongestDecision) {
  const Expectations e = test_expectations();
  TransitionBatchBuilder builder(make_header(e.run_id, e.config_hash), 1, e.obs_dim, e.act_dim, 3);
  std::vector<float> obs(e.obs_dim, 0.0f), act(e.act_dim, 0.0f);
  builder.add(obs, act, 0.0f, obs, false, false, 0.99f, 4);
  builder.add(obs, act, 0.0f, obs, false, false, 0.99f, 0);
  builder.add(obs, act, 0.0f, obs, false, true, 0.99f, 2);
  std::string frame;
  builder.finish(frame);
  proto::TransitionBatch batch;
  ASSERT_TRUE(decode_batch(frame, e, batch).ok());
  EXPECT_EQ(batch.env_steps(), 6u);
  batch.set_crc32c(0);
  batch.set_env_steps(3000);  // 1000 per transition: allowed
  EXPECT_TRUE(decode_batch(encode(batch), e, batch).ok());
  batch.set_crc32c(0);
  batch.set_env_steps(3001);
  const Status s = decode_batch(encode(batch), e, batch);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(reason_label(s.reason()), "out_of_range");
  EXPECT_NE(s.detail().find("claims 3001 env steps for 3 transitions"), std::string::npos)
      << s.detail();
}

TEST(Codec, LargestBatchFrameBoundsAFullBatchAndIsNotFarAboveIt) {
  const Expectations e = test_expectations();
  constexpr std::uint32_t kFull = 512;
  TransitionBatchBuilder builder(make_header(e.run_id, e.config_hash), kMaxActorId, e.obs_dim,
                                 e.act_dim, kFull);
  // Values whose encodings are the longest: every float field set, varints at their maximum.
  std::vector<float> obs(e.obs_dim, -1e5f), act(e.act_dim, -1.0f);
  proto::EpisodeSummary episode;
  episode.set_episode_return(-1e300);
  episode.set_length(std::numeric_limits<std::uint32_t>::max());
  episode.set_success(true);
  episode.set_obstacle_contact(true);
  episode.set_min_distance_m(1.5f);
  episode.set_min_orientation_deg(170.0f);
  episode.set_env_index(std::numeric_limits<std::uint32_t>::max());
  episode.set_capture_avoid(true);
  episode.set_diverged(true);
  for (std::uint32_t i = 0; i < kFull; ++i) {
    builder.add(obs, act, -1e5f, obs, true, true, 0.99f, 1000);
    builder.add_episode(episode);
  }
  builder.set_policy_version(std::numeric_limits<std::uint64_t>::max());
  std::string frame;
  builder.finish(frame);
  const std::size_t bound = largest_batch_frame_bytes(e, kFull);
  EXPECT_LE(frame.size(), bound);
  EXPECT_GE(static_cast<double>(frame.size()), 0.6 * static_cast<double>(bound))
      << frame.size() << " bytes against a bound of " << bound;
  // The learner's limit, twice the bound, passes the frame; half of it does not.
  Expectations limited = e;
  limited.max_frame_bytes = 2 * bound;
  proto::TransitionBatch out;
  EXPECT_TRUE(decode_batch(frame, limited, out).ok());
  limited.max_frame_bytes = frame.size() / 2;
  expect_rejected(decode_batch(frame, limited, out), RejectReason::kTooLarge);
}

}  // namespace
}  // namespace freefloat::transport
