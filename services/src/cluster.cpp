#include "freefloat/services/cluster.hpp"

#include "freefloat/policy/snapshot_proto.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/proto/snapshot.pb.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <stdexcept>

namespace freefloat::services {

ClusterAddresses addresses_for_host(const std::string& host_and_port) {
  std::string host = host_and_port;
  long base = kDefaultBasePort;
  const auto colon = host_and_port.rfind(':');
  if (colon != std::string::npos && host_and_port.find(':') == colon) {
    host = host_and_port.substr(0, colon);
    const std::string port = host_and_port.substr(colon + 1);
    std::size_t used = 0;
    try {
      base = std::stol(port, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != port.size() || base < 1 || base > 65533) {
      throw std::invalid_argument(
          "--learner '" + host_and_port +
          "': the base port must be a number in 1..65533 (HOST or "
          "HOST:BASE; BASE, BASE+1, BASE+2 are ingest, broadcast, requests)");
    }
  }
  if (host.empty() || host.find('/') != std::string::npos) {
    throw std::invalid_argument("--learner '" + host_and_port +
                                "': expected HOST or HOST:BASE (e.g. 127.0.0.1 or 10.0.0.5:6000)");
  }
  const auto at = [&](long p) { return "tcp://" + host + ":" + std::to_string(p); };
  return {at(base), at(base + 1), at(base + 2)};
}

void write_endpoints(const std::string& run_dir, const LearnerEndpoints& e) {
  const nlohmann::json j = {{"ingest", e.addresses.ingest},
                            {"broadcast", e.addresses.broadcast},
                            {"requests", e.addresses.requests},
                            {"metrics", e.metrics_url},
                            {"pid", e.pid}};
  common::write_file_atomically((std::filesystem::path(run_dir) / "endpoints.json").string(),
                                j.dump(2) + "\n");
}

LearnerEndpoints read_endpoints(const std::string& run_dir) {
  const std::string path = (std::filesystem::path(run_dir) / "endpoints.json").string();
  const std::string text = common::read_file(path);
  try {
    const auto j = nlohmann::json::parse(text);
    LearnerEndpoints e;
    e.addresses.ingest = j.at("ingest").get<std::string>();
    e.addresses.broadcast = j.at("broadcast").get<std::string>();
    e.addresses.requests = j.at("requests").get<std::string>();
    e.metrics_url = j.at("metrics").get<std::string>();
    e.pid = j.at("pid").get<int>();
    return e;
  } catch (const nlohmann::json::exception& ex) {
    throw std::runtime_error("'" + path + "' is not a learner endpoints file: " + ex.what());
  }
}

std::uint64_t wire_config_hash(const training::TrainConfig& config) {
  return std::stoull(training::config_hash(config), nullptr, 16);
}

proto::PolicySnapshot to_wire(const policy::PolicySnapshot& snapshot) {
  return policy::to_proto(snapshot);
}

policy::PolicySnapshot from_wire(const proto::PolicySnapshot& message, const std::string& source) {
  return policy::from_proto(message, source);
}

}  // namespace freefloat::services
