// Versions of the files in a run directory, shared by the learner (snapshot
// versions continue above the newest on disk) and the evaluator (skips
// versions already scored).
#pragma once

#include <algorithm>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>

namespace freefloat::services::detail {

// Highest N of DIR/policy-N<extension> (e.g. ".pb", ".json"); 0 if none.
inline std::uint64_t highest_policy_version(const std::filesystem::path& dir,
                                            const std::string& extension) {
  std::uint64_t best = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with("policy-") || !n.ends_with(extension)) continue;
    try {
      best =
          std::max<std::uint64_t>(best, std::stoull(n.substr(7, n.size() - 7 - extension.size())));
    } catch (const std::exception&) {
    }
  }
  return best;
}

}  // namespace freefloat::services::detail
