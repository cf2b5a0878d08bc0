// The tests' side of a service's metrics port: an HTTP GET on loopback (the
// whole response, or "" when nothing answers within 2 s), one series' value
// from the Prometheus text, and the port a service logged.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdint>
#include <optional>
#include <sstream>
#include <string>

namespace freefloat::testing_support {

inline std::string http_get(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{2, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (::send(fd, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size())) {
      char buf[4096];
      ssize_t n;
      while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) out.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return out;
}

// Value of a series (labels included; with or without the counter suffix
// _total) in Prometheus text.
inline std::optional<double> metric(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    for (const std::string& name : {series, series + "_total"}) {
      if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
    }
  }
  return std::nullopt;
}

// The PORT of the first "metrics http://127.0.0.1:PORT" a service logged; 0 if none.
inline int logged_metrics_port(const std::string& log) {
  const std::string marker = "metrics http://127.0.0.1:";
  const auto at = log.find(marker);
  if (at == std::string::npos) return 0;
  try {
    return std::stoi(log.substr(at + marker.size()));
  } catch (const std::exception&) {
    return 0;
  }
}

}  // namespace freefloat::testing_support
