// The policy inside PolicyWeights (join replies and broadcasts): what actors
// act with must be the snapshot the learner wrote, rate feedback included.
#include "freefloat/services/cluster.hpp"

#include "freefloat/policy/random_policy.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace freefloat::services {
namespace {

policy::PolicySnapshot damped_snapshot() {
  policy::RandomPolicyOptions o;
  o.observation_size = 9;
  o.action_size = 3;
  o.hidden = {8};
  policy::PolicySnapshot s = policy::make_random_snapshot(o);
  s.rate_feedback.observation_index = {3, 4, 5};
  s.rate_feedback.gain.resize(3);
  s.rate_feedback.gain << 0.25f, 1.0f, 0.039f;
  return s;
}

TEST(WireSnapshot, RateFeedbackTravelsToTheActors) {
  const policy::PolicySnapshot s = damped_snapshot();
  const proto::PolicySnapshot message = to_wire(s);
  ASSERT_TRUE(message.has_rate_feedback());
  const policy::PolicySnapshot back = from_wire(message, "weights v1");
  EXPECT_EQ(back.rate_feedback.observation_index, s.rate_feedback.observation_index);
  EXPECT_EQ(back.rate_feedback.gain, s.rate_feedback.gain);
  policy::PolicySnapshot plain = s;
  plain.rate_feedback = {};
  EXPECT_FALSE(to_wire(plain).has_rate_feedback());
}

TEST(WireSnapshot, ABrokenRateFeedbackIsRefusedNamingTheSource) {
  proto::PolicySnapshot message = to_wire(damped_snapshot());
  message.mutable_rate_feedback()->set_gain(1, -3.0f);
  EXPECT_THAT([&] { from_wire(message, "weights v7"); },
              ::testing::ThrowsMessage<policy::SnapshotError>(::testing::AllOf(
                  ::testing::HasSubstr("weights v7"), ::testing::HasSubstr("gain 1 is -3"))));
}

}  // namespace
}  // namespace freefloat::services
