// Policy snapshots: a trained actor with everything needed to run it and to
// know what it is (docs/policy.md, "Snapshot format").
//
//   PolicySnapshot s;                 // fill network, normalizer, limits, metadata
//   save_snapshot(s, "runs/r1/snapshots/policy-3.pb");   // atomic write
//   PolicySnapshot t = load_snapshot("runs/r1/snapshots/policy-3.pb");
//
// On disk: a SnapshotEnvelope (proto/snapshot.proto) holding magic,
// format version, payload size, SHA-256 of the payload and the payload (a
// PolicySnapshot message). load_snapshot verifies all of it and validates
// the contents; every failure is a SnapshotError whose message names the
// file and what is wrong.
#pragma once

#include "freefloat/policy/network.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::policy {

// The newest format version this build reads. It writes the oldest version
// that holds the snapshot: 1 without rate feedback and decision interval
// (readable by every freefloat), 2 with rate feedback (format 2 added
// RateFeedback), 3 with a decision interval above 1 (format 3 added it). An
// older reader would run such a policy without the part it does not know,
// so it must refuse the file instead.
inline constexpr std::uint32_t kSnapshotFormatVersion = 3;
inline constexpr std::string_view kSnapshotMagic = "freefloat.policy-snapshot";

class SnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Descriptive fields; see proto/snapshot.proto for each one's meaning.
struct SnapshotMetadata {
  std::string model_name;                      // spec.md section 2, e.g. "ffsm6"
  std::string model_description;               // the model description text, verbatim
  std::string scenario_name;                   // spec.md section 5, e.g. "reach"
  std::vector<std::string> observation_names;  // one per network input
  std::vector<std::string> action_names;       // one per network output
  std::uint64_t policy_version = 0;            // monotonic within a run
  std::uint64_t training_step = 0;
  std::uint64_t env_steps = 0;
  std::string config_hash;
  std::string run_id;
  std::int64_t created_unix_ms = 0;
};

struct PolicySnapshot {
  NetworkWeights network;         // output layer must be tanh
  NormalizerState normalizer;     // empty mean/stddev: no normalisation
  Eigen::VectorXf torque_limits;  // N*m, one per output, > 0
  RateFeedback rate_feedback;     // empty: none
  int decision_interval = 1;      // control steps per network decision, [1, kMaxDecisionInterval]
  SnapshotMetadata metadata;
};

// Throws SnapshotError if the snapshot is not self-consistent: no layers,
// layer sizes that do not chain, bias size != rows, non-finite weights,
// unknown activation, output layer not tanh, normaliser size != input size
// or stddev <= 0 or clip <= 0, torque limits not one positive finite value
// per output, observation/action name counts != input/output sizes, rate
// feedback without one gain >= 0 and one observation index per output,
// decision interval outside [1, kMaxDecisionInterval].
// `source` prefixes the message (a file name).
void validate_snapshot(const PolicySnapshot& snapshot, std::string_view source = "snapshot");

// The envelope bytes (validates first). parse_snapshot is load_snapshot on
// bytes already in memory; `source` names them in errors.
std::string serialize_snapshot(const PolicySnapshot& snapshot);
PolicySnapshot parse_snapshot(std::string_view bytes, std::string_view source);

// Writes atomically (common/atomic_file.hpp): readers see the old or the new file.
void save_snapshot(const PolicySnapshot& snapshot, const std::string& path);
// Errors: missing/unreadable file, not a snapshot (bad magic), a format
// version newer than kSnapshotFormatVersion, truncated file, checksum
// mismatch, invalid contents (validate_snapshot).
PolicySnapshot load_snapshot(const std::string& path);

}  // namespace freefloat::policy
