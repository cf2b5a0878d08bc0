#include "freefloat/training/snapshot_retention.hpp"

#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/run_files.hpp"

#include <filesystem>
#include <iterator>
#include <optional>
#include <system_error>

namespace freefloat::training {

namespace fs = std::filesystem;

namespace {

fs::path snapshot_file(const std::string& run_dir, std::uint64_t version) {
  return fs::path(run_dir) / "snapshots" / ("policy-" + std::to_string(version) + ".pb");
}

std::optional<std::uint64_t> version_of(const std::string& name) {
  if (!name.starts_with("policy-") || !name.ends_with(".pb")) return std::nullopt;
  try {
    std::size_t used = 0;
    const std::string digits = name.substr(7, name.size() - 7 - 3);
    const std::uint64_t v = std::stoull(digits, &used);
    if (used != digits.size()) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace

SnapshotRetention::SnapshotRetention(std::string run_dir, SnapshotRetentionOptions options,
                                     std::int64_t every_env_steps)
    : run_dir_(std::move(run_dir)), options_(options), every_env_steps_(every_env_steps) {
  if (options_.keep_last == 0) return;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(run_dir_) / "snapshots", ec)) {
    const auto version = version_of(e.path().filename().string());
    if (!version) continue;
    try {
      const auto s = policy::load_snapshot(e.path().string());
      snapshots_[*version].interval = interval(s.metadata.env_steps);
    } catch (const std::exception&) {
      // Not a snapshot this run can read: not ours to remove.
    }
  }
  for (auto& [v, entry] : snapshots_) entry.written = ++writes_;
}

std::uint64_t SnapshotRetention::interval(std::uint64_t env_steps) const {
  return every_env_steps_ > 0 ? env_steps / static_cast<std::uint64_t>(every_env_steps_) : 0;
}

bool SnapshotRetention::evaluated(std::uint64_t version) const {
  std::error_code ec;
  return fs::exists(fs::path(run_dir_) / "eval" / ("policy-" + std::to_string(version) + ".json"),
                    ec);
}

bool SnapshotRetention::kept_for_good(std::uint64_t version, std::uint64_t interval,
                                      std::uint64_t best) const {
  if (version == best) return true;
  return options_.keep_every > 0 && interval % static_cast<std::uint64_t>(options_.keep_every) == 0;
}

int SnapshotRetention::written(std::uint64_t version, std::uint64_t env_steps) {
  if (options_.keep_last == 0) return 0;
  snapshots_[version] = {.interval = interval(env_steps), .written = ++writes_};
  std::uint64_t best = 0;
  try {
    if (const auto record = read_best_record(run_dir_)) best = record->policy_version;
  } catch (const std::runtime_error&) {
    // An unreadable best.json names no version; snapshots/best is a copy anyway.
  }
  const auto keep_last = static_cast<std::size_t>(options_.keep_last);
  int removed = 0;
  // Everything but the newest keep_last on disk, oldest first.
  std::size_t newer = snapshots_.size();
  for (auto it = snapshots_.begin(); it != snapshots_.end() && newer > keep_last;) {
    --newer;
    const auto [v, entry] = *it;
    const bool waiting = !evaluated(v) && writes_ - entry.written < 2 * keep_last;
    if (kept_for_good(v, entry.interval, best) || waiting) {
      ++it;
      continue;
    }
    std::error_code ec;
    fs::remove(snapshot_file(run_dir_, v), ec);
    if (ec) {
      ++it;
      continue;
    }
    ++removed;
    it = snapshots_.erase(it);
  }
  return removed;
}

}  // namespace freefloat::training
