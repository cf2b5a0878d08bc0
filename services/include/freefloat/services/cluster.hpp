// Shared pieces of the cluster services (docs/operations.md): where the
// learner's sockets are, how weights travel as PolicyWeights, and how a run's
// config hash appears in message headers.
//
//   ClusterAddresses a = addresses_for_host("10.0.0.5");   // ports 5555..5557
//   proto::PolicySnapshot p = to_wire(snapshot);            // into PolicyWeights.policy
//   policy::PolicySnapshot s = from_wire(p, "weights v3");  // verified like a file
#pragma once

#include "freefloat/policy/snapshot.hpp"
#include "freefloat/proto/cluster.pb.h"
#include "freefloat/training/train_config.hpp"

#include <atomic>
#include <cstdint>
#include <string>

namespace freefloat::services {

// Default ports: ingest 5555, broadcast 5556, requests 5557 (metrics: 9100).
inline constexpr std::uint16_t kDefaultBasePort = 5555;

struct ClusterAddresses {
  std::string ingest = "tcp://127.0.0.1:5555";     // PUSH -> PULL transitions
  std::string broadcast = "tcp://127.0.0.1:5556";  // PUB -> SUB weights
  std::string requests = "tcp://127.0.0.1:5557";   // REQ -> REP join/status/snapshot
};

// "HOST" or "HOST:BASE" -> tcp://HOST:BASE, BASE+1, BASE+2 (BASE 5555 when
// omitted). Throws std::invalid_argument naming the text.
ClusterAddresses addresses_for_host(const std::string& host_and_port);

// RUN_DIR/endpoints.json as the learner writes it after binding (real ports
// of ephemeral binds, plus the metrics URL): read by `train` and tests.
struct LearnerEndpoints {
  ClusterAddresses addresses;
  std::string metrics_url;
  int pid = 0;
};
void write_endpoints(const std::string& run_dir, const LearnerEndpoints& endpoints);
// Throws std::runtime_error naming the file if it is missing or malformed.
LearnerEndpoints read_endpoints(const std::string& run_dir);

// The 16-hex-digit config_hash() as the Header's fixed64.
std::uint64_t wire_config_hash(const training::TrainConfig& config);

// Snapshot <-> the PolicySnapshot message inside PolicyWeights, one
// conversion each way (policy::to_proto / from_proto, no file envelope in
// between). Both validate as a snapshot file is validated
// (policy::validate_snapshot) and throw policy::SnapshotError naming `source`.
proto::PolicySnapshot to_wire(const policy::PolicySnapshot& snapshot);
policy::PolicySnapshot from_wire(const proto::PolicySnapshot& message, const std::string& source);

// What every service loop watches to stop cleanly (set from a signal handler).
using StopFlag = std::atomic<bool>;

}  // namespace freefloat::services
