// A UDP socket (RAII) for Stream Motion: bind, send to a peer, receive with
// a timeout into a caller's buffer. IPv4 and IPv6; nothing allocates after
// construction.
//
//   UdpSocket s("127.0.0.1", 0);                      // ephemeral local port
//   UdpPeer robot = resolve_udp_peer("udp://127.0.0.1:60015");
//   s.send_to(robot, bytes);
//   std::array<std::uint8_t, 256> buf;  UdpPeer from;
//   if (auto n = s.receive(buf, std::chrono::milliseconds(20), &from)) use(buf, *n);
//
// Errors (cannot bind, unresolvable host, send failure) throw
// std::runtime_error naming the address and the OS error.
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace freefloat::bridge {

// A resolved peer address.
struct UdpPeer {
  sockaddr_storage address{};
  socklen_t length = 0;
  bool valid() const { return length > 0; }
  std::string to_string() const;  // "HOST:PORT" / "[HOST]:PORT"
  bool operator==(const UdpPeer& other) const;
};

// Parses "udp://HOST:PORT" (also "HOST:PORT", "[v6]:PORT") and resolves HOST.
// Throws std::invalid_argument quoting the text for a malformed address or a
// port outside 1..65535, std::runtime_error if HOST does not resolve.
UdpPeer resolve_udp_peer(const std::string& url);

class UdpSocket {
 public:
  // Binds to host:port (port 0: an ephemeral port, see local_port()).
  UdpSocket(const std::string& host, std::uint16_t port);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;

  std::uint16_t local_port() const { return port_; }

  // Sends one datagram; throws std::runtime_error if the OS refuses it.
  void send_to(const UdpPeer& peer, std::span<const std::uint8_t> bytes);
  // Waits up to `timeout` for one datagram; returns its size (truncated to
  // buffer.size(); a datagram larger than the buffer returns buffer.size()+1
  // so a caller can tell), or nullopt on timeout. Fills `from` if given.
  std::optional<std::size_t> receive(std::span<std::uint8_t> buffer,
                                     std::chrono::microseconds timeout, UdpPeer* from = nullptr);

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

}  // namespace freefloat::bridge
