#include "freefloat/training/checkpoint.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/sealed_envelope.hpp"
#include "freefloat/proto/checkpoint.pb.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <type_traits>

namespace freefloat::training {

namespace {

namespace fs = std::filesystem;

template <class T, class Field>
void put(const std::vector<T>& v, Field* f) {
  f->Reserve(static_cast<int>(v.size()));
  for (const T& x : v) f->Add(x);
}
template <class T, class Field>
std::vector<T> get(const Field& f) {
  return std::vector<T>(f.begin(), f.end());
}

void put_adam(const learner::AdamMoments& a, proto::AdamState* p) {
  p->set_step(a.step);
  put(a.m, p->mutable_m());
  put(a.v, p->mutable_v());
}
learner::AdamMoments get_adam(const proto::AdamState& p) {
  return {p.step(), get<float>(p.m()), get<float>(p.v())};
}

// The file holds the learner's random streams as portable RngState words.
void put_rng(const common::RngState& s, proto::RngState* p) {
  for (const std::uint64_t w : s.words) p->add_words(w);
  p->set_has_spare_normal(s.has_spare_normal);
  p->set_spare_normal_bits(s.spare_normal_bits);
}

common::RngState get_rng(const proto::RngState& p, const char* what, const std::string& where) {
  if (p.words_size() != 4) {
    throw CheckpointError(where + ": the " + what + " random stream has " +
                          std::to_string(p.words_size()) + " state words, expected 4");
  }
  common::RngState s;
  for (int i = 0; i < 4; ++i) s.words[static_cast<std::size_t>(i)] = p.words(i);
  s.has_spare_normal = p.has_spare_normal();
  s.spare_normal_bits = p.spare_normal_bits();
  try {
    common::Rng probe;
    probe.set_state(s);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(where + ": the " + what + " " + e.what());
  }
  return s;
}

// Format 1 stored the Rng object's bytes; read only where this build's Rng
// has the same size (the words inside are xoshiro's; set_state validates).
common::RngState rng_from_format1_bytes(const std::string& bytes, const char* what,
                                        const std::string& where) {
  static_assert(std::is_trivially_copyable_v<common::Rng>,
                "format 1 checkpoints hold common::Rng as bytes");
  if (bytes.size() != sizeof(common::Rng)) {
    throw CheckpointError(where + ": a format 1 checkpoint, written by an older build: its " +
                          what + " random stream is " + std::to_string(bytes.size()) +
                          " raw bytes, this build's common::Rng " +
                          std::to_string(sizeof(common::Rng)) +
                          "; resume it with the build that wrote it, or start a new run");
  }
  common::Rng rng;
  std::memcpy(static_cast<void*>(&rng), bytes.data(), sizeof rng);
  proto::RngState words;
  put_rng(rng.state(), &words);
  return get_rng(words, what, where);
}

constexpr const char* kReplayStream = "replay sampling";
constexpr const char* kNoiseStream = "TD3 noise";

std::string file_name(std::int64_t env_steps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "checkpoint-%012lld.pb", static_cast<long long>(env_steps));
  return buf;
}

}  // namespace

std::string first_non_finite(const learner::DdpgState& s) {
  const auto bad = [](const std::vector<float>& v) {
    return std::any_of(v.begin(), v.end(), [](float x) { return !std::isfinite(x); });
  };
  if (bad(s.actor)) return "the actor";
  if (bad(s.actor_target)) return "the target actor";
  if (bad(s.actor_average)) return "the averaged actor";
  for (std::size_t k = 0; k < s.critics.size(); ++k) {
    if (bad(s.critics[k])) return "critic " + std::to_string(k + 1);
    if (k < s.critic_targets.size() && bad(s.critic_targets[k]))
      return "target critic " + std::to_string(k + 1);
  }
  if (bad(s.actor_adam.m) || bad(s.actor_adam.v)) return "the actor's optimiser moments";
  for (const auto& a : s.critic_adam)
    if (bad(a.m) || bad(a.v)) return "a critic's optimiser moments";
  return "";
}

std::string serialize_checkpoint(const LearnerCheckpoint& c) {
  proto::LearnerCheckpoint p;
  p.set_run_id(c.run_id);
  p.set_config_hash(c.config_hash);
  p.set_obs_dim(static_cast<std::uint32_t>(c.obs_dim));
  p.set_act_dim(static_cast<std::uint32_t>(c.act_dim));
  const CheckpointCounters& k = c.counters;
  p.set_updates(c.learner.updates);
  p.set_env_steps(k.env_steps);
  p.set_transitions(k.transitions);
  p.set_episodes(k.episodes);
  p.set_weights_version(k.weights_version);
  p.set_latest_snapshot_version(k.latest_snapshot_version);
  p.set_next_snapshot_env_steps(k.next_snapshot_env_steps);
  p.set_wall_seconds(k.wall_seconds);
  p.set_limiter_inserts(k.limiter_inserts);
  p.set_limiter_updates(k.limiter_updates);
  for (bool b : k.recent_success) p.add_recent_success(b);
  p.set_resumes(k.resumes);
  p.set_episodes_diverged(k.episodes_diverged);
  const learner::DdpgState& s = c.learner;
  put(s.actor, p.mutable_actor());
  put(s.actor_target, p.mutable_actor_target());
  put(s.actor_average, p.mutable_actor_average());
  for (const auto& v : s.critics) put(v, p.add_critics()->mutable_values());
  for (const auto& v : s.critic_targets) put(v, p.add_critic_targets()->mutable_values());
  put_adam(s.actor_adam, p.mutable_actor_adam());
  for (const auto& a : s.critic_adam) put_adam(a, p.add_critic_adam());
  p.set_has_normalizer(s.has_normalizer);
  p.set_normalizer_count(s.normalizer_count);
  put(s.normalizer_mean, p.mutable_normalizer_mean());
  put(s.normalizer_m2, p.mutable_normalizer_m2());
  put_rng(s.rng, p.mutable_rng_state());
  put_rng(s.noise_rng, p.mutable_noise_rng_state());
  if (c.replay) {
    const learner::ReplayState& r = *c.replay;
    auto* q = p.mutable_replay();
    q->set_size(r.size);
    q->set_next(r.next);
    q->set_inserted(r.inserted);
    put(r.obs, q->mutable_obs());
    put(r.action, q->mutable_action());
    put(r.next_obs, q->mutable_next_obs());
    put(r.reward, q->mutable_reward());
    put(r.discount, q->mutable_discount());
    put(r.tree, q->mutable_tree());
    q->set_max_priority(r.max_priority);
  }
  std::string payload;
  if (!p.SerializeToString(&payload))
    throw CheckpointError(
        "cannot serialise the learner checkpoint (over 2 GiB? turn "
        "checkpoint.replay off or shrink learner.replay_capacity)");
  proto::CheckpointEnvelope env;
  common::seal(env, kCheckpointMagic, kCheckpointFormatVersion, std::move(payload));
  std::string out;
  if (!env.SerializeToString(&out))
    throw CheckpointError("cannot serialise the checkpoint envelope");
  return out;
}

LearnerCheckpoint parse_checkpoint(std::string_view bytes, std::string_view source) {
  const std::string where(source);
  proto::CheckpointEnvelope env;
  if (!env.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())) ||
      env.magic() != kCheckpointMagic) {
    throw CheckpointError(where + ": not a freefloat learner checkpoint (bad envelope or magic; " +
                          "torn or foreign file)");
  }
  if (env.format_version() == 0 || env.format_version() > kCheckpointFormatVersion) {
    throw CheckpointError(where + ": checkpoint format version " +
                          std::to_string(env.format_version()) + "; this build reads 1.." +
                          std::to_string(kCheckpointFormatVersion));
  }
  const common::SealCheck seal = common::check_seal(env);
  if (seal == common::SealCheck::kTruncated) {
    throw CheckpointError(where + ": truncated checkpoint (payload " +
                          std::to_string(env.payload().size()) + " of " +
                          std::to_string(env.payload_size()) + " bytes)");
  }
  if (seal == common::SealCheck::kModified) {
    throw CheckpointError(where + ": checksum mismatch (the file was modified or torn)");
  }
  proto::LearnerCheckpoint p;
  if (!p.ParseFromString(env.payload()))
    throw CheckpointError(where + ": checkpoint payload does not parse");
  LearnerCheckpoint c;
  c.run_id = p.run_id();
  c.config_hash = p.config_hash();
  c.obs_dim = static_cast<int>(p.obs_dim());
  c.act_dim = static_cast<int>(p.act_dim());
  CheckpointCounters& k = c.counters;
  k.env_steps = p.env_steps();
  k.transitions = p.transitions();
  k.episodes = p.episodes();
  k.weights_version = p.weights_version();
  k.latest_snapshot_version = p.latest_snapshot_version();
  k.next_snapshot_env_steps = p.next_snapshot_env_steps();
  k.wall_seconds = p.wall_seconds();
  k.limiter_inserts = p.limiter_inserts();
  k.limiter_updates = p.limiter_updates();
  k.recent_success = get<bool>(p.recent_success());
  k.resumes = p.resumes();
  k.episodes_diverged = p.episodes_diverged();
  learner::DdpgState& s = c.learner;
  s.updates = p.updates();
  s.actor = get<float>(p.actor());
  s.actor_target = get<float>(p.actor_target());
  s.actor_average = get<float>(p.actor_average());
  for (const auto& v : p.critics()) s.critics.push_back(get<float>(v.values()));
  for (const auto& v : p.critic_targets()) s.critic_targets.push_back(get<float>(v.values()));
  s.actor_adam = get_adam(p.actor_adam());
  for (const auto& a : p.critic_adam()) s.critic_adam.push_back(get_adam(a));
  s.has_normalizer = p.has_normalizer();
  s.normalizer_count = p.normalizer_count();
  s.normalizer_mean = get<double>(p.normalizer_mean());
  s.normalizer_m2 = get<double>(p.normalizer_m2());
  if (env.format_version() >= 2) {
    if (!p.has_rng_state() || !p.has_noise_rng_state()) {
      throw CheckpointError(where + ": checkpoint format " + std::to_string(env.format_version()) +
                            " without its random stream states (rng_state, noise_rng_state)");
    }
    s.rng = get_rng(p.rng_state(), kReplayStream, where);
    s.noise_rng = get_rng(p.noise_rng_state(), kNoiseStream, where);
  } else {
    s.rng = rng_from_format1_bytes(p.rng(), kReplayStream, where);
    s.noise_rng = rng_from_format1_bytes(p.noise_rng(), kNoiseStream, where);
  }
  if (p.has_replay()) {
    const auto& q = p.replay();
    learner::ReplayState r;
    r.size = q.size();
    r.next = q.next();
    r.inserted = q.inserted();
    r.obs = get<float>(q.obs());
    r.action = get<float>(q.action());
    r.next_obs = get<float>(q.next_obs());
    r.reward = get<float>(q.reward());
    r.discount = get<float>(q.discount());
    r.tree = get<double>(q.tree());
    r.max_priority = q.max_priority();
    c.replay = std::move(r);
  }
  if (const std::string part = first_non_finite(c.learner); !part.empty()) {
    throw CheckpointError(where + ": " + part + " holds NaN or infinite values (written by a " +
                          "diverged learner); resume from an earlier checkpoint");
  }
  return c;
}

std::string write_checkpoint(const std::string& run_dir, const LearnerCheckpoint& c, int keep) {
  if (keep < 1)
    throw std::invalid_argument("checkpoint.keep must be >= 1, got " + std::to_string(keep));
  const fs::path dir = fs::path(run_dir) / "checkpoints";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw CheckpointError("cannot create " + dir.string() + ": " + ec.message());
  if (const std::string part = first_non_finite(c.learner); !part.empty()) {
    // The newest good checkpoint stays the one a resume starts from.
    throw CheckpointError("refusing to write a checkpoint at " +
                          std::to_string(c.counters.env_steps) + " env steps: " + part +
                          " holds NaN or infinite values (the updates diverged; lower the " +
                          "learning rates or set learner.grad_clip_norm)");
  }
  const std::string path = (dir / file_name(c.counters.env_steps)).string();
  common::write_file_atomically(path, serialize_checkpoint(c));
  const std::vector<std::string> all = list_checkpoints(run_dir);
  for (std::size_t i = 0; i + static_cast<std::size_t>(keep) < all.size(); ++i)
    fs::remove(all[i], ec);
  return path;
}

LearnerCheckpoint read_checkpoint(const std::string& path) {
  std::string bytes;
  try {
    bytes = common::read_file(path);
  } catch (const std::exception& e) {
    throw CheckpointError(std::string("cannot read checkpoint: ") + e.what());
  }
  return parse_checkpoint(bytes, path);
}

std::vector<std::string> list_checkpoints(const std::string& run_dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(run_dir) / "checkpoints", ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("checkpoint-") && name.ends_with(".pb")) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());  // zero-padded: name order is step order
  return out;
}

LoadedCheckpoint load_latest_checkpoint(const std::string& run_dir) {
  const std::vector<std::string> all = list_checkpoints(run_dir);
  if (all.empty()) {
    throw CheckpointError("no checkpoint in " + (fs::path(run_dir) / "checkpoints").string() +
                          " (the learner writes one every checkpoint.every_seconds and at a "
                          "clean stop; start a new run without --resume)");
  }
  LoadedCheckpoint out;
  for (auto it = all.rbegin(); it != all.rend(); ++it) {
    try {
      out.checkpoint = read_checkpoint(*it);
      out.path = *it;
      return out;
    } catch (const CheckpointError& e) {
      out.refused.push_back(e.what());
      std::error_code ec;
      fs::rename(*it, *it + ".refused", ec);
    }
  }
  std::string why;
  for (const auto& r : out.refused) why += "\n  " + r;
  throw CheckpointError("no checkpoint of " + run_dir + " verifies:" + why);
}

}  // namespace freefloat::training
