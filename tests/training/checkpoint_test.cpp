// Learner checkpoints: a restored learner continues
// bit for bit; a torn or modified checkpoint is refused with a clear error and
// the previous good one is used; and RUN_DIR/episodes.jsonl has the keys the
// report reads.
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/sealed_envelope.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/proto/checkpoint.pb.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

namespace freefloat::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr int kObs = 5, kAct = 2;

learner::LearnerOptions small_options(bool td3, bool per) {
  learner::LearnerOptions o;
  o.hidden = {16, 8};
  o.batch_size = 8;
  o.algorithm = td3 ? learner::Algorithm::kTd3 : learner::Algorithm::kDdpg;
  o.normalize_observations = true;
  o.prioritized_replay = per;
  o.replay_capacity = 64;
  o.seed = 11;
  return o;
}

void fill(learner::ReplayBuffer& replay, learner::Ddpg& ddpg, int n, std::uint64_t seed) {
  common::Rng rng(seed);
  float s[kObs], s2[kObs], a[kAct];
  Eigen::MatrixXf obs(kObs, n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < kObs; ++k) s[k] = obs(k, i) = static_cast<float>(rng.normal());
    for (int k = 0; k < kObs; ++k) s2[k] = static_cast<float>(rng.normal());
    for (int k = 0; k < kAct; ++k) a[k] = static_cast<float>(rng.uniform(-1, 1));
    replay.add(s, a, static_cast<float>(rng.normal()), s2, i % 7 == 0 ? 0.0f : 0.99f);
  }
  ddpg.observe(obs);
}

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              ("freefloat-ckpt-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string str() const { return path_.string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

LearnerCheckpoint make_checkpoint(learner::Ddpg& ddpg, learner::ReplayBuffer* replay,
                                  std::int64_t env_steps) {
  LearnerCheckpoint c;
  c.run_id = "r1";
  c.config_hash = "0123456789abcdef";
  c.obs_dim = kObs;
  c.act_dim = kAct;
  c.counters.env_steps = env_steps;
  c.counters.weights_version = 17;
  c.counters.recent_success = {true, false, true};
  c.counters.limiter_inserts = 100;
  c.counters.limiter_updates = 42;
  c.counters.episodes = 9;
  c.counters.episodes_diverged = 4;
  c.learner = ddpg.save_state();
  if (replay) c.replay = replay->save_state();
  return c;
}

class RestoreContinues : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(RestoreContinues, BitForBitThroughACheckpointFile) {
  const auto [td3, per] = GetParam();
  const auto opts = small_options(td3, per);
  learner::Ddpg a(kObs, kAct, opts);
  learner::ReplayBuffer ra(kObs, kAct, replay_options(opts));
  fill(ra, a, 40, 3);
  for (int i = 0; i < 30; ++i) a.update_from(ra);

  TempDir dir("restore");
  write_checkpoint(dir.str(), make_checkpoint(a, &ra, 40), 2);
  const LoadedCheckpoint loaded = load_latest_checkpoint(dir.str());
  EXPECT_TRUE(loaded.refused.empty());
  EXPECT_EQ(loaded.checkpoint.counters.weights_version, 17u);
  EXPECT_EQ(loaded.checkpoint.counters.recent_success, (std::vector<bool>{true, false, true}));
  EXPECT_EQ(loaded.checkpoint.counters.limiter_updates, 42);
  EXPECT_EQ(loaded.checkpoint.counters.episodes, 9);
  EXPECT_EQ(loaded.checkpoint.counters.episodes_diverged, 4);

  // A fresh learner of the same config, restored, continues exactly as the
  // original does: same replay samples, same TD3 noise, same Adam steps.
  learner::Ddpg b(kObs, kAct, opts);
  learner::ReplayBuffer rb(kObs, kAct, replay_options(opts));
  ASSERT_TRUE(loaded.checkpoint.replay.has_value());
  b.restore_state(loaded.checkpoint.learner);
  rb.restore_state(*loaded.checkpoint.replay);
  EXPECT_EQ(b.updates(), 30);
  fill(ra, a, 30, 9);  // wraps the 64-slot ring
  fill(rb, b, 30, 9);
  for (int i = 0; i < 25; ++i) {
    const auto sa = a.update_from(ra);
    const auto sb = b.update_from(rb);
    ASSERT_EQ(sa.critic_loss, sb.critic_loss) << "update " << i;
  }
  EXPECT_EQ(a.actor_params(), b.actor_params());
  EXPECT_EQ(a.actor_target_params(), b.actor_target_params());
  EXPECT_EQ(a.critic_params(a.critic_count() - 1), b.critic_params(b.critic_count() - 1));
  EXPECT_EQ(a.export_normalizer().mean, b.export_normalizer().mean);
}

INSTANTIATE_TEST_SUITE_P(DdpgTd3UniformPer, RestoreContinues,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()));

TEST(Checkpoint, StateOfAnotherConfigIsRefusedAndLeavesTheLearnerUnchanged) {
  learner::Ddpg a(kObs, kAct, small_options(false, false));
  auto other = small_options(false, false);
  other.hidden = {16, 16};
  learner::Ddpg b(kObs, kAct, other);
  const auto before = b.actor_params();
  try {
    b.restore_state(a.save_state());
    FAIL() << "restored a state of other networks";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("actor has"));
  }
  EXPECT_EQ(b.actor_params(), before);
  auto no_norm = small_options(false, false);
  no_norm.normalize_observations = false;
  learner::Ddpg c(kObs, kAct, no_norm);
  EXPECT_THROW(c.restore_state(a.save_state()), std::invalid_argument);

  learner::ReplayBuffer r(kObs, kAct, replay_options(small_options(false, false)));
  learner::ReplayBuffer per(kObs, kAct, replay_options(small_options(false, true)));
  EXPECT_THROW(per.restore_state(r.save_state()), std::invalid_argument);
}

TEST(Checkpoint, TornOrModifiedNewestIsRefusedAndThePreviousOneUsed) {
  learner::Ddpg ddpg(kObs, kAct, small_options(false, false));
  TempDir dir("torn");
  write_checkpoint(dir.str(), make_checkpoint(ddpg, nullptr, 100), 3);
  const std::string newest = write_checkpoint(dir.str(), make_checkpoint(ddpg, nullptr, 200), 3);
  EXPECT_THAT(newest, HasSubstr("checkpoint-000000000200.pb"));
  const std::string bytes = common::read_file(newest);

  const auto expect_refused = [&](const std::string& damaged, const std::string& why) {
    { std::ofstream(newest, std::ios::binary | std::ios::trunc) << damaged; }
    try {
      read_checkpoint(newest);
      FAIL() << "accepted a damaged checkpoint (" << why << ")";
    } catch (const CheckpointError& e) {
      EXPECT_THAT(e.what(), HasSubstr(newest));
      EXPECT_THAT(e.what(), HasSubstr(why));
    }
  };
  std::string flipped = bytes;
  flipped[flipped.size() - 10] ^= 0x01;
  expect_refused(flipped, "checksum");
  expect_refused(bytes.substr(0, bytes.size() / 2), "");
  expect_refused("not a checkpoint at all", "not a freefloat learner checkpoint");

  // Torn: the loader falls back to the previous one and moves the bad file aside.
  {
    std::ofstream(newest, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 3);
  }
  const LoadedCheckpoint l = load_latest_checkpoint(dir.str());
  EXPECT_EQ(l.checkpoint.counters.env_steps, 100);
  ASSERT_EQ(l.refused.size(), 1u);
  EXPECT_THAT(l.refused[0], HasSubstr("checkpoint-000000000200.pb"));
  EXPECT_TRUE(fs::exists(newest + ".refused"));
  EXPECT_EQ(list_checkpoints(dir.str()).size(), 1u);

  // Nothing good left: a clear error listing why.
  { std::ofstream(l.path, std::ios::binary | std::ios::trunc) << "x"; }
  try {
    load_latest_checkpoint(dir.str());
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no checkpoint of"));
  }
  TempDir empty("empty");
  EXPECT_THROW(load_latest_checkpoint(empty.str()), CheckpointError);
}

TEST(Checkpoint, KeepsOnlyTheNewest) {
  learner::Ddpg ddpg(kObs, kAct, small_options(false, false));
  TempDir dir("keep");
  for (int i = 1; i <= 5; ++i)
    write_checkpoint(dir.str(), make_checkpoint(ddpg, nullptr, i * 10), 2);
  const auto all = list_checkpoints(dir.str());
  ASSERT_EQ(all.size(), 2u);
  EXPECT_THAT(all[0], HasSubstr("000000000040"));
  EXPECT_THAT(all[1], HasSubstr("000000000050"));
  EXPECT_THROW(write_checkpoint(dir.str(), make_checkpoint(ddpg, nullptr, 60), 0),
               std::invalid_argument);
}

// A diverged learner (NaN weights) is never checkpointed: the newest good
// checkpoint stays the one a resume starts from; a file that holds such a
// state anyway is refused on reading, naming the part.
TEST(Checkpoint, ADivergedLearnerIsNeitherWrittenNorReadBack) {
  learner::Ddpg ddpg(kObs, kAct, small_options(false, false));
  TempDir dir("diverged");
  const std::string good = write_checkpoint(dir.str(), make_checkpoint(ddpg, nullptr, 10), 3);
  LearnerCheckpoint bad = make_checkpoint(ddpg, nullptr, 20);
  bad.learner.critics[0][3] = std::numeric_limits<float>::quiet_NaN();
  try {
    write_checkpoint(dir.str(), bad, 3);
    FAIL() << "expected CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_THAT(e.what(), HasSubstr("refusing to write a checkpoint at 20 env steps"));
    EXPECT_THAT(e.what(), HasSubstr("critic 1 holds NaN or infinite values"));
  }
  EXPECT_EQ(list_checkpoints(dir.str()), std::vector<std::string>{good});
  EXPECT_EQ(load_latest_checkpoint(dir.str()).path, good);
  // Bytes of such a state (another tool, an older build) are refused on reading.
  bad.learner.critics[0][3] = 0.0f;
  bad.learner.actor_target[1] = std::numeric_limits<float>::infinity();
  try {
    parse_checkpoint(serialize_checkpoint(bad), "x.pb");
    FAIL() << "expected CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_THAT(e.what(), HasSubstr("x.pb: the target actor holds NaN or infinite values"));
  }
}

TEST(EpisodeLog, OneJsonLinePerEpisodeWithTheReportKeys) {
  TempDir dir("episodes");
  {
    EpisodeLog log(dir.str());
    log.append({.env_steps = 400,
                .actor = 3,
                .episode_return = -12.5,
                .length = 400,
                .success = true,
                .capture_avoid = false,
                .wall_seconds = 1.25,
                .min_d = 0.1,
                .min_theta_deg = 7.5});
    log.append({.env_steps = 800,
                .actor = 0,
                .episode_return = std::nan(""),
                .length = 12,
                .diverged = true});
    log.flush();
  }
  std::ifstream in(dir.path() / "episodes.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto j = nlohmann::json::parse(line);
  EXPECT_EQ(j.at("env_steps").get<std::int64_t>(), 400);
  EXPECT_EQ(j.at("actor").get<int>(), 3);
  EXPECT_DOUBLE_EQ(j.at("return").get<double>(), -12.5);
  EXPECT_EQ(j.at("length").get<int>(), 400);
  EXPECT_TRUE(j.at("success").get<bool>());
  EXPECT_FALSE(j.at("capture_avoid").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("wall_seconds").get<double>(), 1.25);
  EXPECT_DOUBLE_EQ(j.at("min_theta_deg").get<double>(), 7.5);
  EXPECT_FALSE(j.at("diverged").get<bool>());
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_TRUE(nlohmann::json::parse(line).at("return").is_null()) << line;
  EXPECT_TRUE(nlohmann::json::parse(line).at("diverged").get<bool>()) << line;
  EXPECT_FALSE(std::getline(in, line));
}

// The report and scripts read these keys: the first format's, in their order, then
// "diverged" (added last, so a reader of the old keys sees the same line start).
// A full disk loses records, counted, and never throws; writing resumes
// when it can. (episodes.jsonl is a link to /dev/full, which fails every write.)
TEST(EpisodeLog, AFullDiskLosesRecordsWithoutThrowing) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  TempDir dir("episodes-full");
  fs::create_symlink("/dev/full", dir.path() / "episodes.jsonl");
  EpisodeLog log(dir.str());
  EpisodeRecord r;
  r.env_steps = 400;
  r.length = 400;
  for (int i = 0; i < 3; ++i) log.append(r);
  EXPECT_FALSE(log.flush());
  EXPECT_EQ(log.records_lost(), 3u);
  log.append(r);
  EXPECT_FALSE(log.flush());
  EXPECT_EQ(log.records_lost(), 4u);
}

TEST(EpisodeLog, KeepsTheExistingKeysInOrderAndAddsDivergedLast) {
  TempDir dir("episode-keys");
  {
    EpisodeLog log(dir.str());
    log.append({.env_steps = 1, .length = 3, .diverged = true});
  }
  std::ifstream in(dir.path() / "episodes.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  std::vector<std::string> keys;
  const auto j = nlohmann::ordered_json::parse(line);  // outlives items()' proxy
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"env_steps", "actor", "return", "length", "success",
                                            "capture_avoid", "wall_seconds", "min_d",
                                            "min_theta_deg", "diverged"}))
      << line;
  EXPECT_THAT(line, HasSubstr("\"diverged\":true}"));
}

// Re-packs a checkpoint file: `edit` changes the payload message, the
// envelope gets `format` and a fresh SHA-256 (a well-formed file, as an
// older or a buggy writer would leave it).
std::string repack(const std::string& file, std::uint32_t format,
                   const std::function<void(proto::LearnerCheckpoint&)>& edit) {
  proto::CheckpointEnvelope env;
  EXPECT_TRUE(env.ParseFromString(file));
  proto::LearnerCheckpoint p;
  EXPECT_TRUE(p.ParseFromString(env.payload()));
  edit(p);
  std::string payload = p.SerializeAsString();
  env.set_format_version(format);
  env.set_payload_size(payload.size());
  env.set_payload_sha256(common::sha256(payload));
  env.set_payload(std::move(payload));
  return env.SerializeAsString();
}

// The random streams are stored as RngState words (format 2), not as the
// objects' bytes, and a learner restored from them continues bit for bit
// (TD3 target noise and replay sampling both draw from them).
TEST(CheckpointRng, StreamsAreStoredAsPortableWords) {
  const auto opts = small_options(true, false);
  learner::Ddpg a(kObs, kAct, opts);
  learner::ReplayBuffer ra(kObs, kAct, replay_options(opts));
  fill(ra, a, 40, 3);
  for (int i = 0; i < 7; ++i) a.update_from(ra);
  const std::string file = serialize_checkpoint(make_checkpoint(a, &ra, 40));
  proto::CheckpointEnvelope env;
  ASSERT_TRUE(env.ParseFromString(file));
  EXPECT_EQ(env.format_version(), 2u);
  proto::LearnerCheckpoint p;
  ASSERT_TRUE(p.ParseFromString(env.payload()));
  EXPECT_TRUE(p.rng().empty());
  EXPECT_TRUE(p.noise_rng().empty());
  ASSERT_EQ(p.rng_state().words_size(), 4);
  ASSERT_EQ(p.noise_rng_state().words_size(), 4);
  // The words are the stream's own state: a Rng set from them draws what
  // the learner's replay sampler draws next.
  common::RngState words;
  for (int i = 0; i < 4; ++i) words.words[static_cast<std::size_t>(i)] = p.rng_state().words(i);
  words.has_spare_normal = p.rng_state().has_spare_normal();
  words.spare_normal_bits = p.rng_state().spare_normal_bits();
  common::Rng from_file;
  from_file.set_state(words);
  common::Rng from_learner;
  from_learner.set_state(a.save_state().rng);
  for (int i = 0; i < 50; ++i) ASSERT_EQ(from_file.next_u64(), from_learner.next_u64());

  learner::Ddpg b(kObs, kAct, opts);
  learner::ReplayBuffer rb(kObs, kAct, replay_options(opts));
  const LearnerCheckpoint back = parse_checkpoint(file, "mem");
  b.restore_state(back.learner);
  rb.restore_state(*back.replay);
  for (int i = 0; i < 10; ++i)
    ASSERT_EQ(a.update_from(ra).critic_loss, b.update_from(rb).critic_loss) << i;
}

// What a format 1 checkpoint held: the Rng object's bytes.
std::string raw_bytes(const common::RngState& state) {
  common::Rng rng;
  rng.set_state(state);
  std::string out(sizeof rng, '\0');
  std::memcpy(out.data(), static_cast<const void*>(&rng), sizeof rng);
  return out;
}

// Format 1 (raw Rng bytes) is still read when the layout fits.
TEST(CheckpointRng, FormatOneFilesAreStillReadAndContinue) {
  const auto opts = small_options(true, false);
  learner::Ddpg a(kObs, kAct, opts);
  learner::ReplayBuffer ra(kObs, kAct, replay_options(opts));
  fill(ra, a, 40, 3);
  for (int i = 0; i < 5; ++i) a.update_from(ra);
  const learner::DdpgState state = a.save_state();
  const std::string v1 = repack(serialize_checkpoint(make_checkpoint(a, &ra, 40)), 1,
                                [&](proto::LearnerCheckpoint& p) {
                                  p.clear_rng_state();
                                  p.clear_noise_rng_state();
                                  p.set_rng(raw_bytes(state.rng));
                                  p.set_noise_rng(raw_bytes(state.noise_rng));
                                });
  const LearnerCheckpoint back = parse_checkpoint(v1, "old.pb");
  EXPECT_EQ(back.learner.rng, state.rng);
  EXPECT_EQ(back.learner.noise_rng, state.noise_rng);
  learner::Ddpg b(kObs, kAct, opts);
  learner::ReplayBuffer rb(kObs, kAct, replay_options(opts));
  b.restore_state(back.learner);
  rb.restore_state(*back.replay);
  for (int i = 0; i < 10; ++i)
    ASSERT_EQ(a.update_from(ra).critic_loss, b.update_from(rb).critic_loss) << i;
}

TEST(CheckpointRng, BadOrMissingStreamStatesAreRefusedWithTheCause) {
  learner::Ddpg a(kObs, kAct, small_options(false, false));
  const std::string good = serialize_checkpoint(make_checkpoint(a, nullptr, 10));
  const auto refused = [](const std::string& bytes) {
    try {
      parse_checkpoint(bytes, "ckpt.pb");
    } catch (const CheckpointError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_THAT(refused(repack(good, 2,
                             [](proto::LearnerCheckpoint& p) {
                               for (int i = 0; i < 4; ++i) p.mutable_rng_state()->set_words(i, 0);
                             })),
              AllOf(HasSubstr("ckpt.pb"), HasSubstr("replay sampling"),
                    HasSubstr("all four xoshiro256++ words are 0")));
  EXPECT_THAT(refused(repack(good, 2,
                             [](proto::LearnerCheckpoint& p) {
                               p.mutable_noise_rng_state()->mutable_words()->RemoveLast();
                             })),
              AllOf(HasSubstr("TD3 noise"), HasSubstr("3 state words, expected 4")));
  EXPECT_THAT(refused(repack(good, 2, [](proto::LearnerCheckpoint& p) { p.clear_rng_state(); })),
              HasSubstr("without its random stream states"));
  // Format 1 from a build whose Rng had another layout: said so, not a crash.
  EXPECT_THAT(refused(repack(good, 1,
                             [](proto::LearnerCheckpoint& p) {
                               p.clear_rng_state();
                               p.clear_noise_rng_state();
                               p.set_rng(std::string(12, 'x'));
                               p.set_noise_rng(std::string(12, 'x'));
                             })),
              AllOf(HasSubstr("format 1 checkpoint, written by an older build"),
                    HasSubstr("12 raw bytes")));
}

}  // namespace
}  // namespace freefloat::training
