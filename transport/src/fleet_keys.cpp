#include "freefloat/transport/fleet_keys.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/transport/curve.hpp"

#include <filesystem>
#include <stdexcept>

namespace freefloat::transport {

namespace fs = std::filesystem;

std::vector<std::string> fleet_roles(int actors) {
  std::vector<std::string> roles{"learner", "evaluator", "bridge", "operator"};
  for (int k = 1; k <= actors; ++k) roles.push_back("actor-" + std::to_string(k));
  return roles;
}

namespace {

// The pair of `role` in `dir`: kept when both files exist and match, made when neither does.
std::string ensure_pair(const fs::path& dir, const std::string& role, bool regenerate,
                        FleetKeys& out) {
  const fs::path secret = dir / (role + ".secret");
  const fs::path pub = dir / (role + ".public");
  const bool has_secret = fs::exists(secret);
  const bool has_public = fs::exists(pub);
  if (!regenerate && has_secret && has_public) {
    const KeyPair keys = read_keypair(secret.string());
    if (read_public_key(pub.string()) != keys.public_key) {
      throw std::runtime_error(pub.string() + " does not hold the public key of " +
                               secret.string() +
                               " (remove both to make a new pair, or pass --force to remake all)");
    }
    out.kept.push_back(role);
    return keys.public_key;
  }
  if (!regenerate && has_secret != has_public) {
    throw std::runtime_error((has_secret ? pub : secret).string() + " is missing beside " +
                             (has_secret ? secret : pub).string() +
                             " (remove the other file to make a new pair, or pass --force to "
                             "remake all)");
  }
  const KeyPair keys = generate_keypair();
  write_keypair(keys, dir.string(), role, /*overwrite=*/true);
  out.made.push_back(role);
  return keys.public_key;
}

}  // namespace

FleetKeys write_fleet_keys(const std::string& dir, int actors, bool regenerate) {
  if (actors < 1 || actors > 4096) {
    throw std::invalid_argument("a fleet needs 1 to 4096 actor key pairs, got " +
                                std::to_string(actors));
  }
  fs::create_directories(dir);
  FleetKeys out;
  std::string authorized =
      "# The learner's CURVE allow-list (freefloat keygen --fleet): one public key per line.\n";
  std::string bridge_clients =
      "# The bridge's CURVE allow-list (freefloat keygen --fleet): one public key per line.\n";
  for (const std::string& role : fleet_roles(actors)) {
    const std::string key = ensure_pair(dir, role, regenerate, out);
    if (role == "operator") {
      bridge_clients += "# " + role + "\n" + key + "\n";
    } else {
      authorized += "# " + role + "\n" + key + "\n";
      ++out.learner_clients;
    }
  }
  out.authorized = (fs::path(dir) / "authorized").string();
  out.bridge_clients = (fs::path(dir) / "bridge-clients").string();
  common::write_file_atomically(out.authorized, authorized);
  common::write_file_atomically(out.bridge_clients, bridge_clients);
  return out;
}

}  // namespace freefloat::transport
