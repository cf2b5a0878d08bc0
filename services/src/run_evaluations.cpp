#include "run_evaluations.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <filesystem>
#include <stdexcept>

namespace freefloat::services {

namespace fs = std::filesystem;

// A snapshot request for the run's best (snapshots/best, kept by the
// evaluator): the file and its version, or why not. The version comes from
// the file itself, not best.json, which the evaluator writes just after it.
void answer_best_snapshot(const proto::SnapshotRequest& request, const std::string& run_dir,
                          proto::Reply& reply) {
  if (request.version() != 0) {
    reply.mutable_error()->set_code(proto::ERROR_BAD_REQUEST);
    reply.mutable_error()->set_message(
        "a snapshot request names a version or asks for the best, not both");
    return;
  }
  const fs::path file = fs::path(run_dir) / "snapshots" / "best";
  try {
    std::error_code ec;
    if (!fs::exists(file, ec)) {
      reply.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
      reply.mutable_error()->set_message(
          "no snapshot evaluated yet: snapshots/best appears after the evaluator's first "
          "evaluation (is an evaluator running on this run?)");
      return;
    }
    const std::string bytes = common::read_file(file.string());
    const std::uint64_t version =
        policy::parse_snapshot(bytes, file.string()).metadata.policy_version;
    auto* sr = reply.mutable_snapshot();
    sr->set_snapshot_file(bytes);
    sr->set_version(version);
    sr->set_best(true);
  } catch (const std::exception& e) {
    // (error and snapshot are one oneof: setting the error drops the snapshot)
    reply.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
    reply.mutable_error()->set_message(std::string("the run's best snapshot cannot be read: ") +
                                       e.what());
  }
}

// The newest RUN_DIR/eval/policy-<N>.json with N > `after`, parsed; nullopt
// if none (or it does not parse yet: it is written atomically, so that means
// not ours).
std::optional<std::pair<std::uint64_t, nlohmann::json>> newest_evaluation(
    const std::string& run_dir, std::uint64_t after) {
  std::uint64_t best = after;
  fs::path file;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(run_dir) / "eval", ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with("policy-") || !n.ends_with(".json")) continue;
    try {
      const std::uint64_t v = std::stoull(n.substr(7, n.size() - 12));
      if (v > best) {
        best = v;
        file = e.path();
      }
    } catch (const std::exception&) {
    }
  }
  if (best == after) return std::nullopt;
  try {
    return std::make_pair(best, nlohmann::json::parse(common::read_file(file.string())));
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace freefloat::services
