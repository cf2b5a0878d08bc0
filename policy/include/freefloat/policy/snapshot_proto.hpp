// A policy snapshot as its Protobuf message (proto/snapshot.proto), for
// carrying it inside other messages (the cluster's weights broadcast)
// without a snapshot file's envelope. Files: snapshot.hpp.
#pragma once

#include "freefloat/policy/snapshot.hpp"
#include "freefloat/proto/snapshot.pb.h"

#include <string_view>

namespace freefloat::policy {

// Validates (validate_snapshot) and converts; throws SnapshotError.
proto::PolicySnapshot to_proto(const PolicySnapshot& snapshot);
// Converts and validates; `source` prefixes the error message.
PolicySnapshot from_proto(const proto::PolicySnapshot& message, std::string_view source);

}  // namespace freefloat::policy
