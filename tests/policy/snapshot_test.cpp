#include "freefloat/policy/snapshot.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot_proto.hpp"

#include "freefloat/common/sealed_envelope.hpp"
#include "freefloat/proto/snapshot.pb.h"
#include "test_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>

namespace freefloat::policy {
namespace {

using ::testing::HasSubstr;
using testing::ScratchDir;
using testing::slurp;

PolicySnapshot sample() {
  RandomPolicyOptions o;
  o.observation_size = 5;
  o.action_size = 3;
  o.hidden = {7, 4};
  o.seed = 11;
  PolicySnapshot s = make_random_snapshot(o);
  s.torque_limits << 6.0f, 6.0f, 3.0f;
  SnapshotMetadata& m = s.metadata;
  m.model_name = "ffsm6";
  m.model_description = "name: ffsm6\nbase: {mass: 1700}\n";
  m.scenario_name = "reach";
  m.observation_names = {"q1", "q2", "dq1", "d", "theta"};
  m.action_names = {"tau1", "tau2", "tau3"};
  m.policy_version = 42;
  m.training_step = 123456789012ull;
  m.env_steps = 987654321ull;
  m.config_hash = "c0ffee";
  m.run_id = "run-2024-01";
  m.created_unix_ms = 1700000000123;
  return s;
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// An envelope around an arbitrary payload, with a correct checksum, so that
// content checks can be reached past the integrity checks.
std::string envelope_for(const proto::PolicySnapshot& payload, std::uint32_t version = 1) {
  proto::SnapshotEnvelope e;
  e.set_magic(std::string(kSnapshotMagic));
  e.set_format_version(version);
  const std::string bytes = payload.SerializeAsString();
  e.set_payload_size(bytes.size());
  e.set_payload_sha256(common::sha256(bytes));
  e.set_payload(bytes);
  return e.SerializeAsString();
}

proto::PolicySnapshot payload_of(const PolicySnapshot& s) {
  proto::SnapshotEnvelope e;
  EXPECT_TRUE(e.ParseFromString(serialize_snapshot(s)));
  proto::PolicySnapshot p;
  EXPECT_TRUE(p.ParseFromString(e.payload()));
  return p;
}

TEST(Snapshot, RoundTripIsBitExactWithAllMetadata) {
  ScratchDir dir;
  const PolicySnapshot s = sample();
  const std::string path = dir.file("policy.pb");
  save_snapshot(s, path);
  const PolicySnapshot t = load_snapshot(path);
  ASSERT_EQ(t.network.layers.size(), s.network.layers.size());
  for (std::size_t i = 0; i < s.network.layers.size(); ++i) {
    const DenseLayer& a = s.network.layers[i];
    const DenseLayer& b = t.network.layers[i];
    ASSERT_EQ(a.weight.rows(), b.weight.rows());
    ASSERT_EQ(a.weight.cols(), b.weight.cols());
    EXPECT_EQ(std::memcmp(a.weight.data(), b.weight.data(), a.weight.size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(a.bias.data(), b.bias.data(), a.bias.size() * sizeof(float)), 0);
    EXPECT_EQ(a.activation, b.activation);
  }
  EXPECT_EQ(t.normalizer.mean, s.normalizer.mean);
  EXPECT_EQ(t.normalizer.stddev, s.normalizer.stddev);
  EXPECT_EQ(t.normalizer.clip, s.normalizer.clip);
  EXPECT_EQ(t.torque_limits, s.torque_limits);
  const SnapshotMetadata& a = s.metadata;
  const SnapshotMetadata& b = t.metadata;
  EXPECT_EQ(b.model_name, a.model_name);
  EXPECT_EQ(b.model_description, a.model_description);
  EXPECT_EQ(b.scenario_name, a.scenario_name);
  EXPECT_EQ(b.observation_names, a.observation_names);
  EXPECT_EQ(b.action_names, a.action_names);
  EXPECT_EQ(b.policy_version, a.policy_version);
  EXPECT_EQ(b.training_step, a.training_step);
  EXPECT_EQ(b.env_steps, a.env_steps);
  EXPECT_EQ(b.config_hash, a.config_hash);
  EXPECT_EQ(b.run_id, a.run_id);
  EXPECT_EQ(b.created_unix_ms, a.created_unix_ms);
  // Deterministic bytes: saving what was loaded reproduces the file.
  EXPECT_EQ(serialize_snapshot(t), slurp(path));
}

TEST(Snapshot, EmptyNormaliserRoundTrips) {
  PolicySnapshot s = sample();
  s.normalizer = {};
  const PolicySnapshot t = parse_snapshot(serialize_snapshot(s), "mem");
  EXPECT_EQ(t.normalizer.mean.size(), 0);
  EXPECT_EQ(t.normalizer.stddev.size(), 0);
}

// The message form (what the cluster's weights broadcast carries) is the
// file's payload: one conversion each way, the same bytes, the same checks.
TEST(SnapshotMessage, IsTheFilesPayloadAndIsValidatedBothWays) {
  PolicySnapshot s = sample();
  s.rate_feedback.observation_index = {2, 2, 0};
  s.rate_feedback.gain.resize(3);
  s.rate_feedback.gain << 0.25f, 0.0f, 1.5f;
  const proto::PolicySnapshot m = to_proto(s);
  proto::SnapshotEnvelope e;
  ASSERT_TRUE(e.ParseFromString(serialize_snapshot(s)));
  proto::PolicySnapshot payload;
  ASSERT_TRUE(payload.ParseFromString(e.payload()));
  EXPECT_EQ(m.SerializeAsString(), payload.SerializeAsString());
  const PolicySnapshot t = from_proto(m, "weights v3");
  EXPECT_EQ(serialize_snapshot(t), serialize_snapshot(s));
  // A message whose layers do not chain is refused with its source named.
  proto::PolicySnapshot bad = m;
  bad.mutable_layers(1)->set_inputs(99);
  try {
    from_proto(bad, "weights v4");
    FAIL() << "expected SnapshotError";
  } catch (const SnapshotError& err) {
    EXPECT_THAT(err.what(), HasSubstr("weights v4"));
  }
  // And an invalid snapshot is never turned into a message.
  PolicySnapshot nan = s;
  nan.network.layers[0].bias(0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(to_proto(nan), SnapshotError);
}

std::uint32_t format_version_of(const std::string& bytes) {
  proto::SnapshotEnvelope e;
  EXPECT_TRUE(e.ParseFromString(bytes));
  return e.format_version();
}

TEST(Snapshot, RateFeedbackRoundTripsAndOnlyItMakesAVersionTwoFile) {
  PolicySnapshot s = sample();
  // Without feedback: version 1, which every earlier freefloat reads.
  EXPECT_EQ(format_version_of(serialize_snapshot(s)), 1u);
  s.rate_feedback.observation_index = {2, 2, 0};
  s.rate_feedback.gain.resize(3);
  s.rate_feedback.gain << 0.25f, 0.0f, 1.5f;
  const std::string bytes = serialize_snapshot(s);
  EXPECT_EQ(format_version_of(bytes), 2u);
  const PolicySnapshot t = parse_snapshot(bytes, "mem");
  EXPECT_EQ(t.rate_feedback.observation_index, s.rate_feedback.observation_index);
  EXPECT_EQ(t.rate_feedback.gain, s.rate_feedback.gain);
  EXPECT_TRUE(parse_snapshot(serialize_snapshot(sample()), "mem").rate_feedback.empty());
}

TEST(SnapshotLoad, RateFeedbackInAVersionOneFileOrOutOfRangeIsRefused) {
  PolicySnapshot s = sample();
  s.rate_feedback.observation_index = {2, 2, 0};
  s.rate_feedback.gain = Eigen::VectorXf::Constant(3, 0.5f);
  const proto::PolicySnapshot payload = payload_of(s);
  EXPECT_THAT([&] { parse_snapshot(envelope_for(payload, 1), "v1.pb"); },
              ::testing::ThrowsMessage<SnapshotError>(
                  HasSubstr("v1.pb: snapshot says format version 1 but has rate feedback")));
  proto::PolicySnapshot bad = payload;
  bad.mutable_rate_feedback()->set_observation_index(1, 4000000000u);
  EXPECT_THAT([&] { parse_snapshot(envelope_for(bad, 2), "bad.pb"); },
              ::testing::ThrowsMessage<SnapshotError>(
                  HasSubstr("rate feedback of output 1 reads observation element 1073741824, "
                            "outside the 5 network inputs")));
  bad = payload;
  bad.mutable_rate_feedback()->mutable_gain()->RemoveLast();
  EXPECT_THAT([&] { parse_snapshot(envelope_for(bad, 2), "short.pb"); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr("rate feedback has 2 gains")));
}

TEST(Snapshot, ADecisionIntervalRoundTripsAndOnlyItMakesAVersionThreeFile) {
  PolicySnapshot s = sample();
  s.decision_interval = 4;
  const std::string bytes = serialize_snapshot(s);
  EXPECT_EQ(format_version_of(bytes), 3u);
  EXPECT_EQ(parse_snapshot(bytes, "mem").decision_interval, 4);
  EXPECT_EQ(from_proto(to_proto(s), "wire").decision_interval, 4);
  // Every step (1) stays the older format, and reads back as 1.
  s.decision_interval = 1;
  EXPECT_EQ(format_version_of(serialize_snapshot(s)), 1u);
  EXPECT_EQ(parse_snapshot(serialize_snapshot(s), "mem").decision_interval, 1);
  s.rate_feedback.observation_index = {2, 2, 0};
  s.rate_feedback.gain = Eigen::VectorXf::Constant(3, 0.5f);
  s.decision_interval = 2;
  EXPECT_EQ(format_version_of(serialize_snapshot(s)), 3u);
}

TEST(SnapshotLoad, ADecisionIntervalInAnOlderFormatOrOutOfRangeIsRefused) {
  PolicySnapshot s = sample();
  s.decision_interval = 5;
  const proto::PolicySnapshot payload = payload_of(s);
  EXPECT_THAT([&] { parse_snapshot(envelope_for(payload, 2), "v2.pb"); },
              ::testing::ThrowsMessage<SnapshotError>(
                  HasSubstr("v2.pb: snapshot says format version 2 but has a decision interval")));
  proto::PolicySnapshot bad = payload;
  bad.set_decision_interval(5000);
  EXPECT_THAT([&] { parse_snapshot(envelope_for(bad, 3), "big.pb"); },
              ::testing::ThrowsMessage<SnapshotError>(
                  HasSubstr("decision interval is 5000 control steps (allowed: 1 to 1000)")));
  s.decision_interval = 0;
  EXPECT_THAT([&] { serialize_snapshot(s); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr("decision interval is 0")));
}

TEST(SnapshotLoad, MissingFile) {
  ScratchDir dir;
  EXPECT_THAT([&] { load_snapshot(dir.file("nope.pb")); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr("nope.pb: no such snapshot file")));
}

TEST(SnapshotLoad, NotASnapshot) {
  ScratchDir dir;
  write_bytes(dir.file("x.pb"), "name: ffsm6\nthis is a YAML file, not a snapshot\n");
  EXPECT_THAT(
      [&] { load_snapshot(dir.file("x.pb")); },
      ::testing::ThrowsMessage<SnapshotError>(HasSubstr("not a freefloat policy snapshot")));
  write_bytes(dir.file("empty.pb"), "");
  EXPECT_THAT([&] { load_snapshot(dir.file("empty.pb")); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr("truncated")));
}

TEST(SnapshotLoad, FutureVersion) {
  ScratchDir dir;
  write_bytes(dir.file("v4.pb"), envelope_for(payload_of(sample()), kSnapshotFormatVersion + 1));
  EXPECT_THAT([&] { load_snapshot(dir.file("v4.pb")); },
              ::testing::ThrowsMessage<SnapshotError>(
                  HasSubstr("format version 4 is newer than this build reads (up to 3)")));
}

TEST(SnapshotLoad, Truncated) {
  ScratchDir dir;
  const std::string bytes = serialize_snapshot(sample());
  for (const std::size_t keep :
       {std::size_t{10}, std::size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
    write_bytes(dir.file("cut.pb"), bytes.substr(0, keep));
    EXPECT_THAT([&] { load_snapshot(dir.file("cut.pb")); },
                ::testing::ThrowsMessage<SnapshotError>(HasSubstr("truncated")))
        << "kept " << keep << " of " << bytes.size() << " bytes";
  }
}

TEST(SnapshotLoad, ChecksumMismatch) {
  ScratchDir dir;
  std::string bytes = serialize_snapshot(sample());
  bytes[bytes.size() - 20] ^= 0x01;  // inside the payload (the envelope's last field)
  write_bytes(dir.file("tampered.pb"), bytes);
  EXPECT_THAT([&] { load_snapshot(dir.file("tampered.pb")); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr("checksum mismatch")));
}

struct BadPayloadCase {
  const char* name;
  void (*edit)(proto::PolicySnapshot&);
  const char* message;
};

class SnapshotLoadBadContents : public ::testing::TestWithParam<BadPayloadCase> {};

TEST_P(SnapshotLoadBadContents, IsRejectedWithAClearMessage) {
  ScratchDir dir;
  proto::PolicySnapshot p = payload_of(sample());
  GetParam().edit(p);
  write_bytes(dir.file("bad.pb"), envelope_for(p));
  EXPECT_THAT([&] { load_snapshot(dir.file("bad.pb")); },
              ::testing::ThrowsMessage<SnapshotError>(HasSubstr(GetParam().message)));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SnapshotLoadBadContents,
    ::testing::Values(
        BadPayloadCase{"LayersDoNotChain",
                       [](proto::PolicySnapshot& p) {
                         // layer 1 now takes 6 inputs from layer 0's 7 outputs
                         p.mutable_layers(1)->set_inputs(6);
                         p.mutable_layers(1)->mutable_weight()->Truncate(4 * 6);
                       },
                       "layer 0 has 7 outputs but layer 1 takes 6 inputs"},
        BadPayloadCase{"WeightCountWrong",
                       [](proto::PolicySnapshot& p) { p.mutable_layers(0)->add_weight(1.0f); },
                       "layer 0 declares 7 x 5 but stores 36 weights"},
        BadPayloadCase{"BiasCountWrong",
                       [](proto::PolicySnapshot& p) { p.mutable_layers(2)->add_bias(1.0f); },
                       "layer 2 stores 4 biases for 3 outputs"},
        BadPayloadCase{"NanWeight",
                       [](proto::PolicySnapshot& p) {
                         p.mutable_layers(1)->set_weight(3,
                                                         std::numeric_limits<float>::quiet_NaN());
                       },
                       "layer 1 weight element"},
        BadPayloadCase{"NoLayers", [](proto::PolicySnapshot& p) { p.clear_layers(); }, "no layers"},
        BadPayloadCase{"UnknownActivation",
                       [](proto::PolicySnapshot& p) {
                         p.mutable_layers(0)->set_activation(proto::ACTIVATION_UNSPECIFIED);
                       },
                       "layer 0 has activation code 0"},
        BadPayloadCase{"ObservationLayoutSize",
                       [](proto::PolicySnapshot& p) { p.add_observation_names("extra"); },
                       "observation layout names 6 entries but the network takes 5 inputs"},
        BadPayloadCase{"ActionNames", [](proto::PolicySnapshot& p) { p.clear_action_names(); },
                       "0 action names for 3 network outputs"},
        BadPayloadCase{"TorqueLimits",
                       [](proto::PolicySnapshot& p) { p.set_torque_limits(2, -1.0f); },
                       "torque limit 2 is -1"},
        BadPayloadCase{"NormaliserSize",
                       [](proto::PolicySnapshot& p) { p.mutable_normalizer()->add_mean(0.0f); },
                       "normaliser has 6 means"}),
    [](const ::testing::TestParamInfo<BadPayloadCase>& info) { return info.param.name; });

TEST(SnapshotSave, RefusesAnInvalidSnapshotAndNamesABadPath) {
  ScratchDir dir;
  PolicySnapshot s = sample();
  s.metadata.observation_names.pop_back();
  EXPECT_THROW(save_snapshot(s, dir.file("x.pb")), SnapshotError);
  EXPECT_THAT([&] { save_snapshot(sample(), dir.file("no/such/dir/x.pb")); },
              ::testing::Throws<std::runtime_error>());
}

}  // namespace
}  // namespace freefloat::policy
