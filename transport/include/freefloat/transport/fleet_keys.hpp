// The CURVE keys of a whole fleet in one directory (docs/deployment.md
// "CURVE keys"): one key pair per role and the two allow-lists the servers
// read, made once and kept, so `freefloat keygen --fleet DIR` can run at
// every start of a deployment (compose's keygen service) without changing
// a key a running peer already holds.
//
//   DIR/learner.{secret,public}     the learner's server keys (and its healthcheck's client keys)
//   DIR/evaluator.{secret,public}   the evaluator, a client of the learner
//   DIR/bridge.{secret,public}      the HIL bridge: server keys of its socket, client keys to the
//   learner DIR/operator.{secret,public}    an operator's client keys for the bridge (fault resets,
//   missions) DIR/actor-K.{secret,public}     one pair per actor, K = 1..actors DIR/authorized the
//   learner's allow-list: learner, evaluator, bridge, every actor DIR/bridge-clients the bridge's
//   allow-list: operator
#pragma once

#include <string>
#include <vector>

namespace freefloat::transport {

struct FleetKeys {
  std::vector<std::string> made;  // role names whose pairs were written now
  std::vector<std::string> kept;  // role names whose existing pairs were kept
  std::string authorized;         // path of the learner's allow-list
  std::string bridge_clients;     // path of the bridge's allow-list
  int learner_clients = 0;        // keys on the learner's allow-list
};

// Every role of the fleet for `actors` actors, in the order above.
std::vector<std::string> fleet_roles(int actors);

// Makes the missing key pairs of fleet_roles(actors) in `dir` (created if
// missing), keeps the existing ones (each checked with read_keypair), and
// rewrites both allow-lists from the public keys. With `regenerate` every
// pair is made anew. Throws std::invalid_argument for actors outside
// [1, 4096] and std::runtime_error naming the file for a role with only one
// of its two files, a public key that does not belong to its secret, or a
// file that cannot be written.
FleetKeys write_fleet_keys(const std::string& dir, int actors, bool regenerate = false);

}  // namespace freefloat::transport
