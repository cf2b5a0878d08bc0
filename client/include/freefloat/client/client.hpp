// Tools that talk to a running learner over its request socket:
// `freefloat status` and `freefloat pull`.
//
//   proto::StatusReply s = query_status(addresses_for_host("127.0.0.1").requests);
//   std::cout << status_table(s);
//   std::uint64_t v = pull_snapshot(requests, "policy.pb");              // the latest
//   pull_snapshot(requests, "best.pb", {.best = true});                 // the run's best
#pragma once

#include "freefloat/proto/cluster.pb.h"
#include "freefloat/transport/endpoints.hpp"

#include <chrono>
#include <cstdint>
#include <string>

namespace freefloat::client {

// `socket` carries CURVE client keys for a learner that uses CURVE
// (docs/operations.md, "Security"). Throws std::runtime_error when the
// learner does not answer within `timeout` (x3 attempts) or answers with an
// error (its message).
proto::StatusReply query_status(const std::string& requests_endpoint,
                                std::chrono::milliseconds timeout = std::chrono::milliseconds(1000),
                                const transport::SocketOptions& socket = {});
// A human-readable table of the learner's state and its actors.
std::string status_table(const proto::StatusReply& status);
// Which snapshot pull_snapshot asks for.
struct SnapshotChoice {
  std::uint64_t version = 0;  // 0: the latest
  bool best = false;          // the run's best-ranked (snapshots/best); version must be 0
};

// Fetches a snapshot, verifies it like a file read from disk and writes it
// atomically to `out`; returns its version. Waits at most `timeout` per
// attempt (3 attempts), as query_status; the default is longer because a
// learner may be busy writing a checkpoint when asked. Asking a learner
// that predates `best` for the best is an error, not its latest.
std::uint64_t pull_snapshot(const std::string& requests_endpoint, const std::string& out,
                            SnapshotChoice choice = {}, const transport::SocketOptions& socket = {},
                            std::chrono::milliseconds timeout = std::chrono::milliseconds(5000));

}  // namespace freefloat::client
