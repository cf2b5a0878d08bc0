// Endpoint addresses of the cluster's sockets, parsed and validated at the edge
// (command line, config) before any socket sees them.
//
//   Address a = parse_address("tcp://127.0.0.1:5555");   // or "ipc:///tmp/x", "inproc://w"
//   Address b = parse_address("5555");                    // shorthand: tcp://127.0.0.1:5555
//   require_local_unless_allowed(a, allow_remote, "--allow-remote");
//   socket.bind(a.to_string());
//
// Services bind to loopback unless told otherwise:
// binding a non-loopback tcp address needs an explicit opt-in.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace freefloat::common {

enum class Scheme { kTcp, kIpc, kInproc };

struct Address {
  Scheme scheme = Scheme::kTcp;
  // tcp: an IPv4 address, an IPv6 address (without brackets), a host name, or
  // "*" (all interfaces, bind only).
  std::string host;
  // tcp: 1..65535, or 0 for "*" (an ephemeral port, bind only).
  std::uint16_t port = 0;
  // ipc: the socket file path; inproc: the name.
  std::string path;

  // The ZeroMQ endpoint string ("tcp://[::1]:5555", "ipc:///tmp/x", ...).
  std::string to_string() const;
  // ipc and inproc always; tcp for 127.0.0.0/8, ::1 and "localhost".
  bool is_local() const;
  // "*" host or port: usable for bind only.
  bool is_wildcard() const { return scheme == Scheme::kTcp && (host == "*" || port == 0); }
};

// Accepts tcp://HOST:PORT, tcp://[IPV6]:PORT, ipc://PATH, inproc://NAME, and a
// bare port number meaning tcp://127.0.0.1:PORT. Throws std::invalid_argument
// naming the text and the accepted forms.
Address parse_address(std::string_view text);

// As parse_address, and refuses wildcards (a connect needs a concrete peer).
Address parse_connect_address(std::string_view text);

// tcp://127.0.0.1:PORT (PORT 0: ephemeral).
Address loopback_tcp(std::uint16_t port);

// Throws std::invalid_argument if `address` is not local and `allow_remote` is
// false, telling the user which option (`option_name`) opts in.
void require_local_unless_allowed(const Address& address, bool allow_remote,
                                  std::string_view option_name);

// Remote access is secure by default: binding beyond loopback
// (`allow_remote`) needs CURVE keys (`curve`) or the explicit `insecure`
// opt-in. Throws std::invalid_argument naming both ways out; `service` names
// the command ("learner", "bridge serve").
void require_curve_for_remote(std::string_view service, bool allow_remote, bool curve,
                              bool insecure);

}  // namespace freefloat::common
