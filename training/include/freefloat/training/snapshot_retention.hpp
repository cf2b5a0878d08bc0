// Which versioned snapshots (RUN_DIR/snapshots/policy-N.pb) a run keeps, so a
// long run does not fill its disk with one file per evaluation interval:
//
//   SnapshotRetention keep(run_dir, config.snapshots, config.evaluation.every_env_steps);
//   ...write_snapshot(run_dir, snap)...
//   keep.written(snap.metadata.policy_version, snap.metadata.env_steps);  // may remove older ones
//
// Kept: the newest keep_last; every keep_every-th evaluation interval (a
// snapshot taken in interval k = env_steps / every_env_steps with
// k % keep_every == 0), so the whole run stays sampled; the best one
// (best.json); and one not yet evaluated (no eval/policy-N.json) until
// 2 x keep_last snapshots have been written after it (an evaluator still
// working on it needs the file). snapshots/latest and snapshots/best are copies and are
// never removed. keep_last 0 keeps everything.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace freefloat::training {

struct SnapshotRetentionOptions {
  int keep_last = 50;   // newest versioned snapshots kept; 0 = keep every one
  int keep_every = 10;  // also keep one per this many evaluation intervals; 0 = none
  bool operator==(const SnapshotRetentionOptions&) const = default;
};

class SnapshotRetention {
 public:
  // Reads the env steps of the snapshots already in RUN_DIR/snapshots (a
  // resumed run); a file that does not load is left alone and not counted.
  SnapshotRetention(std::string run_dir, SnapshotRetentionOptions options,
                    std::int64_t every_env_steps);

  // Records snapshot `version`, just written at `env_steps`, and removes the
  // versioned files that fall outside the rules above. Returns how many it
  // removed; a file it cannot remove stays and is tried again next time.
  int written(std::uint64_t version, std::uint64_t env_steps);

  std::size_t tracked() const { return snapshots_.size(); }

 private:
  bool kept_for_good(std::uint64_t version, std::uint64_t interval, std::uint64_t best) const;
  bool evaluated(std::uint64_t version) const;
  std::uint64_t interval(std::uint64_t env_steps) const;

  std::string run_dir_;
  SnapshotRetentionOptions options_;
  std::int64_t every_env_steps_;
  struct Entry {
    std::uint64_t interval = 0;  // env_steps / every_env_steps
    std::uint64_t written = 0;   // order of writing (files found at the start: by version)
  };
  std::map<std::uint64_t, Entry> snapshots_;  // by version
  std::uint64_t writes_ = 0;
};

}  // namespace freefloat::training
