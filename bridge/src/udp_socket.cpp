#include "freefloat/bridge/udp_socket.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace freefloat::bridge {
namespace {

std::string os_error() { return std::strerror(errno); }

// Splits "udp://HOST:PORT" into host and port, validating both.
std::pair<std::string, std::uint16_t> split_url(const std::string& url) {
  std::string rest = url;
  const std::string scheme = "udp://";
  if (rest.rfind(scheme, 0) == 0) {
    rest = rest.substr(scheme.size());
  } else if (rest.find("://") != std::string::npos) {
    throw std::invalid_argument("address '" + url +
                                "': only udp:// is supported (udp://HOST:PORT)");
  }
  std::string host;
  std::string port_text;
  if (!rest.empty() && rest.front() == '[') {
    const auto close = rest.find(']');
    if (close == std::string::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      throw std::invalid_argument("address '" + url + "': expected udp://[IPv6]:PORT");
    }
    host = rest.substr(1, close - 1);
    port_text = rest.substr(close + 2);
  } else {
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0) {
      throw std::invalid_argument("address '" + url + "': expected udp://HOST:PORT");
    }
    host = rest.substr(0, colon);
    port_text = rest.substr(colon + 1);
  }
  if (port_text.empty() || port_text.size() > 5 ||
      port_text.find_first_not_of("0123456789") != std::string::npos) {
    throw std::invalid_argument("address '" + url + "': port '" + port_text +
                                "' is not a number in 1..65535");
  }
  const long port = std::stol(port_text);
  if (port < 1 || port > 65535) {
    throw std::invalid_argument("address '" + url + "': port " + port_text +
                                " is outside 1..65535");
  }
  return {host, static_cast<std::uint16_t>(port)};
}

addrinfo* resolve(const std::string& host, std::uint16_t port, bool passive) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = passive ? AI_PASSIVE : 0;
  addrinfo* result = nullptr;
  const std::string service = std::to_string(port);
  const int rc = getaddrinfo(host.c_str(), service.c_str(), &hints, &result);
  if (rc != 0 || result == nullptr) {
    throw std::runtime_error("cannot resolve UDP host '" + host + "': " + gai_strerror(rc));
  }
  return result;
}

}  // namespace

std::string UdpPeer::to_string() const {
  char host[INET6_ADDRSTRLEN] = {};
  std::uint16_t port = 0;
  if (address.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&address);
    inet_ntop(AF_INET, &a->sin_addr, host, sizeof host);
    port = ntohs(a->sin_port);
    return std::string(host) + ":" + std::to_string(port);
  }
  if (address.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&address);
    inet_ntop(AF_INET6, &a->sin6_addr, host, sizeof host);
    port = ntohs(a->sin6_port);
    return std::string("[").append(host).append("]:").append(std::to_string(port));
  }
  return "(no address)";
}

bool UdpPeer::operator==(const UdpPeer& other) const {
  return length == other.length && std::memcmp(&address, &other.address, length) == 0;
}

UdpPeer resolve_udp_peer(const std::string& url) {
  const auto [host, port] = split_url(url);
  addrinfo* info = resolve(host, port, false);
  UdpPeer peer;
  std::memcpy(&peer.address, info->ai_addr, info->ai_addrlen);
  peer.length = info->ai_addrlen;
  freeaddrinfo(info);
  return peer;
}

UdpSocket::UdpSocket(const std::string& host, std::uint16_t port) {
  addrinfo* info = resolve(host, port, true);
  const std::string where = host + ":" + std::to_string(port);
  fd_ = ::socket(info->ai_family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    freeaddrinfo(info);
    throw std::runtime_error("cannot create a UDP socket for " + where + ": " + os_error());
  }
  if (::bind(fd_, info->ai_addr, info->ai_addrlen) != 0) {
    const std::string err = os_error();
    freeaddrinfo(info);
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("cannot bind UDP " + where + ": " + err +
                             " (is another robot-sim or client using the port?)");
  }
  freeaddrinfo(info);
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = bound.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
                                      : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

UdpSocket::UdpSocket(UdpSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), port_(other.port_) {}

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    port_ = other.port_;
  }
  return *this;
}

void UdpSocket::send_to(const UdpPeer& peer, std::span<const std::uint8_t> bytes) {
  const ssize_t n = ::sendto(fd_, bytes.data(), bytes.size(), 0,
                             reinterpret_cast<const sockaddr*>(&peer.address), peer.length);
  if (n < 0 || static_cast<std::size_t>(n) != bytes.size()) {
    throw std::runtime_error("UDP send to " + peer.to_string() + " failed: " + os_error());
  }
}

std::optional<std::size_t> UdpSocket::receive(std::span<std::uint8_t> buffer,
                                              std::chrono::microseconds timeout, UdpPeer* from) {
  pollfd p{fd_, POLLIN, 0};
  // ppoll, not poll: a 4 ms controller cycle needs sub-millisecond waits.
  const long long us = timeout.count() < 0 ? 0 : static_cast<long long>(timeout.count());
  const timespec ts{static_cast<time_t>(us / 1000000), static_cast<long>((us % 1000000) * 1000)};
  const int rc = ::ppoll(&p, 1, &ts, nullptr);
  if (rc == 0) return std::nullopt;
  if (rc < 0) {
    if (errno == EINTR) return std::nullopt;
    throw std::runtime_error("UDP poll failed: " + os_error());
  }
  sockaddr_storage src{};
  socklen_t len = sizeof src;
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_TRUNC,
                               reinterpret_cast<sockaddr*>(&src), &len);
  if (n < 0) {
    // ECONNREFUSED: an ICMP port-unreachable from an earlier send (no robot
    // listening). Report it as nothing received; the watchdog decides.
    if (errno == ECONNREFUSED || errno == EINTR || errno == EAGAIN) return std::nullopt;
    throw std::runtime_error("UDP receive failed: " + os_error());
  }
  if (from != nullptr) {
    from->address = src;
    from->length = len;
  }
  const auto size = static_cast<std::size_t>(n);
  return size > buffer.size() ? buffer.size() + 1 : size;
}

}  // namespace freefloat::bridge
