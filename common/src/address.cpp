#include "freefloat/common/address.hpp"

#include <arpa/inet.h>

#include <cctype>
#include <stdexcept>

namespace freefloat::common {
namespace {

constexpr std::string_view kForms =
    "expected tcp://HOST:PORT, tcp://[IPV6]:PORT, ipc://PATH, inproc://NAME or a bare PORT "
    "(meaning tcp://127.0.0.1:PORT)";

[[noreturn]] void fail(std::string_view text, std::string_view why) {
  throw std::invalid_argument("address '" + std::string(text) + "': " + std::string(why) + "; " +
                              std::string(kForms));
}

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

std::uint16_t parse_port(std::string_view text, std::string_view port) {
  if (port == "*") return 0;
  if (!all_digits(port) || port.size() > 5) fail(text, "port must be 1..65535 or *");
  const unsigned long v = std::stoul(std::string(port));
  if (v < 1 || v > 65535) fail(text, "port must be 1..65535 or *");
  return static_cast<std::uint16_t>(v);
}

bool valid_hostname(std::string_view h) {
  if (h.empty() || h.size() > 253) return false;
  for (char c : h) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_')) {
      return false;
    }
  }
  return h.front() != '-' && h.front() != '.';
}

}  // namespace

std::string Address::to_string() const {
  switch (scheme) {
    case Scheme::kTcp: {
      const std::string h = host.find(':') != std::string::npos ? "[" + host + "]" : host;
      return "tcp://" + h + ":" + (port == 0 ? std::string("*") : std::to_string(port));
    }
    case Scheme::kIpc:
      return "ipc://" + path;
    case Scheme::kInproc:
      return "inproc://" + path;
  }
  return {};
}

bool Address::is_local() const {
  if (scheme != Scheme::kTcp) return true;
  if (host == "localhost" || host == "::1") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  return false;
}

Address parse_address(std::string_view text) {
  Address a;
  if (all_digits(text)) {
    a.host = "127.0.0.1";
    a.port = parse_port(text, text);
    if (a.port == 0) fail(text, "port must be 1..65535");
    return a;
  }
  const std::size_t sep = text.find("://");
  if (sep == std::string_view::npos) fail(text, "no scheme");
  const std::string_view scheme = text.substr(0, sep);
  const std::string_view rest = text.substr(sep + 3);
  if (scheme == "ipc" || scheme == "inproc") {
    a.scheme = scheme == "ipc" ? Scheme::kIpc : Scheme::kInproc;
    if (rest.empty()) fail(text, "empty path or name");
    // Linux limits a unix socket path to 107 bytes (sun_path).
    if (a.scheme == Scheme::kIpc && rest.size() > 107) fail(text, "ipc path over 107 bytes");
    for (char c : rest) {
      if (static_cast<unsigned char>(c) < 0x20) fail(text, "control character in path");
    }
    a.path = std::string(rest);
    return a;
  }
  if (scheme != "tcp") fail(text, "unknown scheme '" + std::string(scheme) + "'");
  std::string_view host;
  std::string_view port;
  if (!rest.empty() && rest.front() == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      fail(text, "IPv6 address must be written [ADDR]:PORT");
    }
    host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
    in6_addr v6{};
    if (inet_pton(AF_INET6, std::string(host).c_str(), &v6) != 1) {
      fail(text, "'" + std::string(host) + "' is not an IPv6 address");
    }
  } else {
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string_view::npos) fail(text, "no port");
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) fail(text, "IPv6 addresses need brackets");
    if (host != "*" && !valid_hostname(host))
      fail(text, "invalid host '" + std::string(host) + "'");
  }
  a.host = std::string(host);
  a.port = parse_port(text, port);
  return a;
}

Address parse_connect_address(std::string_view text) {
  Address a = parse_address(text);
  if (a.is_wildcard()) fail(text, "a connect address needs a concrete host and port, not *");
  return a;
}

Address loopback_tcp(std::uint16_t port) {
  Address a;
  a.host = "127.0.0.1";
  a.port = port;
  return a;
}

void require_local_unless_allowed(const Address& address, bool allow_remote,
                                  std::string_view option_name) {
  if (allow_remote || address.is_local()) return;
  throw std::invalid_argument("refusing to bind " + address.to_string() +
                              ": not a loopback address, and remote access is off by default; "
                              "use a 127.0.0.1/::1/ipc/inproc address, or pass " +
                              std::string(option_name) +
                              " (and configure CURVE keys, docs/protocol.md)");
}

void require_curve_for_remote(std::string_view service, bool allow_remote, bool curve,
                              bool insecure) {
  if (!allow_remote || curve || insecure) return;
  throw std::invalid_argument(
      std::string(service) +
      ": --allow-remote without CURVE would let any host that reaches these ports use them "
      "unauthenticated; give --curve-server-key and --curve-authorized (keys from `freefloat "
      "keygen`, docs/operations.md \"Security\"), or add --insecure to run open on a network "
      "you trust");
}

}  // namespace freefloat::common
