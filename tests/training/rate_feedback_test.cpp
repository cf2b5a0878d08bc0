// learner.joint_rate_feedback end to end on the training side: the config
// key, the joint-rate indices it resolves to, and the snapshots a run writes
// (which every actor, the evaluator and the bridge run).
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/training/trainer.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

namespace freefloat::training {
namespace {

TEST(RateFeedbackConfig, RoundTripsChangesTheHashAndResolvesToTheJointRates) {
  const TrainConfig c = parse_train_config(
      "scenario: reach\nlearner: {joint_rate_feedback: [0.25, 1, 1, 0.25, 1, 0.039]}\n",
      "test.yaml");
  const TrainConfig again = parse_train_config(to_yaml(c), "round-trip");
  EXPECT_EQ(again.learner.joint_rate_feedback, (std::vector<double>{0.25, 1, 1, 0.25, 1, 0.039}));
  EXPECT_EQ(config_hash(again), config_hash(c));
  const TrainConfig plain = parse_train_config("scenario: reach\n", "plain");
  EXPECT_NE(config_hash(plain), config_hash(c));
  EXPECT_EQ(to_yaml(plain).find("joint_rate_feedback"), std::string::npos);  // old hashes kept

  // ffsm6's layout: q1..q6 then dq1..dq6 (docs/observation.md).
  const envs::ObservationLayout layout = envs::make_observation_layout(6, false);
  EXPECT_EQ(rate_feedback_indices(c.learner, layout), (std::vector<int>{6, 7, 8, 9, 10, 11}));
  EXPECT_TRUE(rate_feedback_indices(plain.learner, layout).empty());
  learner::LearnerOptions seven = c.learner;
  seven.joint_rate_feedback.push_back(0.5);
  EXPECT_THAT([&] { rate_feedback_indices(seven, layout); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("7 gains but the observation has no joint rate 'dq7'")));
  EXPECT_THROW(
      parse_train_config("scenario: reach\nlearner: {joint_rate_feedback: [1, nan]}\n", "bad.yaml"),
      common::ConfigError);
}

TEST(RateFeedbackConfig, ASingleProcessRunWritesItIntoItsSnapshots) {
  const TrainConfig c = parse_train_config(
      "scenario: reach3-fixed-base\nenvs: 2\nmax_env_steps: 1200\nlearning_starts: 300\n"
      "random_steps: 0\nupdates_per_env_step: 0.25\nscenario_overrides: {episode_steps: 100}\n"
      "learner: {hidden: [16, 16], batch_size: 64, normalize_observations: true,\n"
      "  joint_rate_feedback: [0.5, 0.25, 2]}\n"
      "evaluation: {every_env_steps: 600, episodes: 2}\n",
      "test.yaml");
  const std::string dir = ::testing::TempDir() + "/freefloat-rate-feedback-run";
  std::filesystem::remove_all(dir);
  std::ostringstream progress;
  TrainerOptions hooks;
  hooks.progress = &progress;
  const RunSummary run = train_single_process(c, dir, hooks);
  EXPECT_EQ(run.env_steps, 1200);
  const policy::PolicySnapshot s = policy::load_snapshot(dir + "/snapshots/latest");
  ASSERT_FALSE(s.rate_feedback.empty());
  EXPECT_EQ(s.rate_feedback.observation_index, (std::vector<int>{3, 4, 5}));  // dq1..dq3
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(s.metadata.observation_names[static_cast<std::size_t>(
                  s.rate_feedback.observation_index[static_cast<std::size_t>(k)])],
              "dq" + std::to_string(k + 1));
  EXPECT_FLOAT_EQ(s.rate_feedback.gain(2), 2.0f);
  // The loaded policy applies it: a fast joint 3 is braked to the bound.
  const policy::Policy p(s);
  auto ws = p.make_workspace();
  Eigen::VectorXf obs = Eigen::VectorXf::Zero(p.observation_size());
  obs(5) = 100.0f;  // dq3 in rad/s
  Eigen::VectorXf a(3);
  p.act(obs, a, ws);
  EXPECT_EQ(a(2), -1.0f);
}

// What a snapshot runs is what the learner trained: Ddpg::act and the Policy
// built from its exports agree, with and without normalisation, on inputs
// beyond the normaliser's clip (joint rates of tens of rad/s).
TEST(RateFeedbackConfig, ExportedPolicyActsAsTheLearnerDoes) {
  for (const bool normalise : {false, true}) {
    SCOPED_TRACE(normalise ? "normalised" : "not normalised");
    learner::LearnerOptions o;
    o.hidden = {16, 16};
    o.batch_size = 8;
    o.final_layer_init = 0.3;
    o.normalize_observations = normalise;
    o.joint_rate_feedback = {0.01, 0.02};
    learner::Ddpg ddpg(6, 2, o, {2, 3});
    ddpg.observe(Eigen::MatrixXf::Random(6, 100));
    const policy::Policy exported(ddpg.export_actor(), ddpg.export_normalizer(),
                                  Eigen::Vector2f(6.0f, 3.0f), ddpg.rate_feedback());
    auto ws = exported.make_workspace();
    Eigen::VectorXf obs(6), from_policy(2);
    obs << 0.3f, -0.2f, 30.0f, -12.0f, 8.0f, 0.1f;
    float from_learner[2];
    ddpg.act(obs.data(), from_learner);
    exported.act(obs, from_policy, ws);
    EXPECT_NEAR(from_policy(0), from_learner[0], 1e-5f);
    EXPECT_NEAR(from_policy(1), from_learner[1], 1e-5f);
  }
}

}  // namespace
}  // namespace freefloat::training
