// Learner checkpoints: the state `freefloat learner --resume RUN_DIR` needs to
// continue a run where it stopped (docs/operations.md, "Checkpoints and
// --resume"; format proto/checkpoint.proto).
//
//   LearnerCheckpoint c{.run_id = "r1", .config_hash = config_hash(cfg), ...};
//   c.learner = ddpg.save_state();                       // networks, Adam, normaliser, RNG
//   if (cfg.checkpoint.replay) c.replay = replay.save_state();
//   write_checkpoint("runs/r1", c, cfg.checkpoint.keep); // atomic, keeps the newest `keep`
//   LoadedCheckpoint l = load_latest_checkpoint("runs/r1");  // newest that verifies
//   ddpg.restore_state(l.checkpoint.learner);
//
// Files: RUN_DIR/checkpoints/checkpoint-<env steps, 12 digits>.pb, each a
// CheckpointEnvelope with the SHA-256 of its payload. A file that is torn,
// truncated, modified or of an unknown format is refused with a
// CheckpointError naming the file and the cause; load_latest_checkpoint then
// falls back to the previous one and says which files it refused.
#pragma once

#include "freefloat/learner/ddpg.hpp"
#include "freefloat/learner/replay.hpp"

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::training {

// 2: the learner's random streams as portable common::RngState words. Format
// 1 files (raw Rng object bytes) are still read; they resume only on a build
// with the same Rng layout, which the learner checks by size.
inline constexpr std::uint32_t kCheckpointFormatVersion = 2;
inline constexpr std::string_view kCheckpointMagic = "freefloat.learner-checkpoint";

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The learner service's counters, saved beside the learner's state.
struct CheckpointCounters {
  std::int64_t env_steps = 0;
  std::int64_t transitions = 0;
  std::int64_t episodes = 0;
  std::uint64_t weights_version = 0;
  std::uint64_t latest_snapshot_version = 0;
  std::int64_t next_snapshot_env_steps = -1;
  double wall_seconds = 0.0;  // summed over the learner's runs (resumes)
  std::int64_t limiter_inserts = 0;
  std::int64_t limiter_updates = 0;
  std::vector<bool> recent_success;  // newest last
  std::uint32_t resumes = 0;
  std::int64_t episodes_diverged = 0;  // of `episodes`, ended by a physics divergence
};

struct LearnerCheckpoint {
  std::string run_id;
  std::string config_hash;  // training::config_hash of the run's config
  int obs_dim = 0;
  int act_dim = 0;
  CheckpointCounters counters;
  learner::DdpgState learner;
  std::optional<learner::ReplayState> replay;  // only with checkpoint.replay
};

// Serialises into an envelope / parses and verifies one (`source` names the
// bytes in errors). parse throws CheckpointError: not a checkpoint (magic),
// newer format, truncated (payload size), checksum mismatch, unparseable
// payload, a missing or invalid random stream state (common::Rng::set_state).
// The first part of a learner state holding a NaN or infinite value ("the
// actor", "critic 2", "a critic's optimiser moments", ...), or "" if none:
// a diverged state, which no checkpoint keeps or brings back.
std::string first_non_finite(const learner::DdpgState& state);

std::string serialize_checkpoint(const LearnerCheckpoint& checkpoint);
LearnerCheckpoint parse_checkpoint(std::string_view bytes, std::string_view source);

// Writes RUN_DIR/checkpoints/checkpoint-<env_steps>.pb atomically, then
// deletes all but the newest `keep` (>= 1) checkpoints; returns the path.
std::string write_checkpoint(const std::string& run_dir, const LearnerCheckpoint& checkpoint,
                             int keep);
// Reads one file (CheckpointError naming it, also when unreadable).
LearnerCheckpoint read_checkpoint(const std::string& path);

// Checkpoint files of a run, oldest first.
std::vector<std::string> list_checkpoints(const std::string& run_dir);

struct LoadedCheckpoint {
  LearnerCheckpoint checkpoint;
  std::string path;
  std::vector<std::string> refused;  // the error of each newer file that failed to verify
};
// The newest checkpoint that verifies. Newer files that fail are renamed to
// <name>.refused (kept for inspection, out of the way of the next resume).
// Throws CheckpointError if the run has none, or none verifies (listing why).
LoadedCheckpoint load_latest_checkpoint(const std::string& run_dir);

}  // namespace freefloat::training
