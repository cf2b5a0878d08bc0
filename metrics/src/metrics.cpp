#include "freefloat/metrics/metrics.hpp"

#include "freefloat/common/address.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace freefloat::metrics {
namespace {

bool valid_metric_name(std::string_view n) {
  if (n.empty()) return false;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const char c = n[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':';
    if (!alpha && !(i > 0 && c >= '0' && c <= '9')) return false;
  }
  return true;
}

bool valid_label_name(std::string_view n) {
  if (n.empty() || n.starts_with("__")) return false;  // __ is reserved by Prometheus
  for (std::size_t i = 0; i < n.size(); ++i) {
    const char c = n[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    if (!alpha && !(i > 0 && c >= '0' && c <= '9')) return false;
  }
  return true;
}

void escape_into(std::string& out, std::string_view s, bool quote) {
  for (char c : s) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (quote && c == '"') {
      out += "\\\"";
    } else {
      out += c;
    }
  }
}

std::string render_labels(const Labels& labels) {
  if (labels.empty()) return {};
  std::string s = "{";
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (i > 0) s += ',';
    s += labels[i].first;
    s += "=\"";
    escape_into(s, labels[i].second, true);
    s += '"';
  }
  s += '}';
  return s;
}

void append_value(std::string& out, double v) {
  if (std::isnan(v)) {
    out += "NaN";
  } else if (std::isinf(v)) {
    out += v > 0 ? "+Inf" : "-Inf";
  } else {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
    out.append(buf, r.ptr);
  }
}

std::int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

void Counter::inc(double by) {
  if (!(by >= 0.0)) {
    throw std::invalid_argument("Counter::inc(" + std::to_string(by) +
                                "): counters only go up; use a Gauge");
  }
  value_.fetch_add(by, std::memory_order_relaxed);
}

std::string MetricSample::key() const { return name + render_labels(labels); }

MetricsRegistry::Child& MetricsRegistry::child(std::string_view name, std::string_view help,
                                               const Labels& labels, MetricType type) {
  const std::string n(name);
  if (!valid_metric_name(name)) {
    throw std::invalid_argument("metric name '" + n + "' is invalid: use [a-zA-Z_:][a-zA-Z0-9_:]*");
  }
  if (type == MetricType::kCounter && !name.ends_with("_total")) {
    throw std::invalid_argument("counter '" + n + "' must end in _total (Prometheus convention)");
  }
  if (type == MetricType::kGauge && name.ends_with("_total")) {
    throw std::invalid_argument("gauge '" + n + "' must not end in _total (that marks counters)");
  }
  std::vector<std::string> names;
  for (const auto& [k, v] : labels) {
    if (!valid_label_name(k)) {
      throw std::invalid_argument("label name '" + k + "' of metric '" + n +
                                  "' is invalid: use [a-zA-Z_][a-zA-Z0-9_]*, not starting __");
    }
    names.push_back(k);
  }
  std::lock_guard lock(mutex_);
  auto it = families_.find(name);
  if (it == families_.end()) {
    it = families_.emplace(n, Family{type, std::string(help), names, {}}).first;
  }
  Family& f = it->second;
  if (f.type != type || f.help != help) {
    throw std::invalid_argument("metric '" + n +
                                "' is already registered with another type or help text");
  }
  if (f.label_names != names) {
    throw std::invalid_argument("metric '" + n +
                                "': every member of a family needs the same label names");
  }
  const std::string key = render_labels(labels);
  auto c = f.children.find(key);
  if (c == f.children.end()) {
    Child fresh{labels, nullptr, nullptr};
    if (type == MetricType::kCounter) {
      fresh.counter = std::make_unique<Counter>();
    } else {
      fresh.gauge = std::make_unique<Gauge>();
    }
    c = f.children.emplace(key, std::move(fresh)).first;
  }
  return c->second;
}

Counter& MetricsRegistry::counter(std::string_view name, std::string_view help,
                                  const Labels& labels) {
  return *child(name, help, labels, MetricType::kCounter).counter;
}

Gauge& MetricsRegistry::gauge(std::string_view name, std::string_view help, const Labels& labels) {
  return *child(name, help, labels, MetricType::kGauge).gauge;
}

bool MetricsRegistry::remove(std::string_view name, const Labels& labels) {
  std::lock_guard lock(mutex_);
  const auto it = families_.find(name);
  if (it == families_.end()) return false;
  return it->second.children.erase(render_labels(labels)) > 0;
}

std::string MetricsRegistry::render_prometheus() const {
  std::string out;
  std::lock_guard lock(mutex_);
  for (const auto& [name, f] : families_) {
    out += "# HELP ";
    out += name;
    out += ' ';
    escape_into(out, f.help, false);
    out += "\n# TYPE ";
    out += name;
    out += f.type == MetricType::kCounter ? " counter\n" : " gauge\n";
    for (const auto& [labels, c] : f.children) {
      out += name;
      out += labels;
      out += ' ';
      append_value(out, c.counter ? c.counter->value() : c.gauge->value());
      out += '\n';
    }
  }
  return out;
}

std::vector<MetricSample> MetricsRegistry::collect() const {
  std::vector<MetricSample> samples;
  std::lock_guard lock(mutex_);
  for (const auto& [name, f] : families_) {
    for (const auto& [labels, c] : f.children) {
      samples.push_back(
          {name, c.labels, f.type, c.counter ? c.counter->value() : c.gauge->value()});
    }
  }
  return samples;
}

// ---- MetricsHttpServer -----------------------------------------------------

MetricsHttpServer::MetricsHttpServer(const MetricsRegistry& registry, MetricsServerOptions options)
    : registry_(registry), options_(std::move(options)) {
  if (options_.host == "localhost") options_.host = "127.0.0.1";
  common::Address a;
  a.host = options_.host;
  a.port = options_.port;
  common::require_local_unless_allowed(a, options_.allow_remote, "allow_remote (--allow-remote)");
  sockaddr_storage addr{};
  socklen_t len = 0;
  int family = AF_INET;
  auto* v4 = reinterpret_cast<sockaddr_in*>(&addr);
  auto* v6 = reinterpret_cast<sockaddr_in6*>(&addr);
  if (inet_pton(AF_INET, options_.host.c_str(), &v4->sin_addr) == 1) {
    v4->sin_family = AF_INET;
    v4->sin_port = htons(options_.port);
    len = sizeof(sockaddr_in);
  } else if (inet_pton(AF_INET6, options_.host.c_str(), &v6->sin6_addr) == 1) {
    family = AF_INET6;
    v6->sin6_family = AF_INET6;
    v6->sin6_port = htons(options_.port);
    len = sizeof(sockaddr_in6);
  } else {
    throw std::invalid_argument("metrics host '" + options_.host +
                                "' is not an IPv4 or IPv6 address (or localhost)");
  }
  const std::string where =
      "metrics endpoint " + options_.host + ":" + std::to_string(options_.port);
  listen_fd_ = ::socket(family, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(where + ": socket: " + std::strerror(errno));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
      ::listen(listen_fd_, 16) != 0 || ::pipe2(wake_fd_, O_CLOEXEC) != 0) {
    const int err = errno;
    ::close(listen_fd_);
    throw std::runtime_error("cannot listen on " + where + ": " + std::strerror(err));
  }
  sockaddr_storage bound{};
  socklen_t blen = sizeof bound;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &blen);
  port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&bound)->sin_port
                                  : reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  thread_ = std::thread([this] { run(); });
}

MetricsHttpServer::~MetricsHttpServer() {
  const char byte = 1;
  (void)!::write(wake_fd_[1], &byte, 1);
  thread_.join();
  ::close(listen_fd_);
  ::close(wake_fd_[0]);
  ::close(wake_fd_[1]);
}

std::string MetricsHttpServer::url() const {
  const bool v6 = options_.host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + options_.host + "]" : options_.host) + ":" +
         std::to_string(port_) + "/metrics";
}

void MetricsHttpServer::run() {
  for (;;) {
    pollfd fds[2] = {{listen_fd_, POLLIN, 0}, {wake_fd_[0], POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if (fds[1].revents != 0) return;
    if ((fds[0].revents & POLLIN) == 0) continue;
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) continue;  // the client went away before we accepted
    // A client that asks and then does not read must not hold the server in
    // send() once the socket buffers are full: sends give up after
    // read_timeout as reads do.
    const auto ms = options_.read_timeout.count();
    const timeval limit{static_cast<time_t>(ms / 1000), static_cast<suseconds_t>(ms % 1000 * 1000)};
    ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &limit, sizeof limit);
    serve(fd);
    // Lingering close: closing with unread request bytes (a 431) makes the
    // kernel send RST, which can destroy the response before the client
    // reads it. Half-close, then discard what the client still sends, for a
    // bounded time and amount.
    ::shutdown(fd, SHUT_WR);
    char sink[4096];
    std::size_t drained = 0;
    pollfd p{fd, POLLIN, 0};
    while (drained < (std::size_t{1} << 20) && ::poll(&p, 1, 100) > 0) {
      const ssize_t n = ::recv(fd, sink, sizeof sink, 0);
      if (n <= 0) break;
      drained += static_cast<std::size_t>(n);
    }
    ::close(fd);
  }
}

namespace {

void send_all(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::send(fd, data.data(), data.size(), MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // client gone, or not reading within SO_SNDTIMEO: nothing to do
    data.remove_prefix(static_cast<std::size_t>(n));
  }
}

void respond(int fd, int code, std::string_view reason, std::string_view content_type,
             std::string_view body, bool head) {
  std::string r = "HTTP/1.1 " + std::to_string(code) + " " + std::string(reason) + "\r\n";
  r += "Content-Type: " + std::string(content_type) + "\r\n";
  r += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  if (code == 405) r += "Allow: GET, HEAD\r\n";
  r += "Connection: close\r\n\r\n";
  if (!head) r += body;
  send_all(fd, r);
}

}  // namespace

void MetricsHttpServer::serve(int fd) {
  std::string req;
  const auto deadline = std::chrono::steady_clock::now() + options_.read_timeout;
  char buf[2048];
  while (req.find("\r\n\r\n") == std::string::npos) {
    if (req.size() > options_.max_request_bytes) {
      respond(fd, 431, "Request Header Fields Too Large", "text/plain", "request too large\n",
              false);
      return;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return;  // too slow: drop it
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return;
    req.append(buf, static_cast<std::size_t>(n));
  }
  if (req.size() > options_.max_request_bytes + 4) {
    respond(fd, 431, "Request Header Fields Too Large", "text/plain", "request too large\n", false);
    return;
  }
  ++requests_;
  // Request line: METHOD SP TARGET SP HTTP/1.x
  const std::string_view line = std::string_view(req).substr(0, req.find("\r\n"));
  const std::size_t s1 = line.find(' ');
  const std::size_t s2 = s1 == std::string_view::npos ? s1 : line.find(' ', s1 + 1);
  if (s2 == std::string_view::npos || !line.substr(s2 + 1).starts_with("HTTP/1.")) {
    respond(fd, 400, "Bad Request", "text/plain", "bad request line\n", false);
    return;
  }
  const std::string_view method = line.substr(0, s1);
  std::string_view target = line.substr(s1 + 1, s2 - s1 - 1);
  target = target.substr(0, target.find('?'));
  const bool head = method == "HEAD";
  if (method != "GET" && !head) {
    respond(fd, 405, "Method Not Allowed", "text/plain", "only GET and HEAD\n", false);
  } else if (target == "/healthz" || target == "/readyz") {
    const bool health = target == "/healthz";
    const auto& check = health ? options_.unhealthy : options_.not_ready;
    const std::string why = check ? check() : std::string();
    if (why.empty()) {
      respond(fd, 200, "OK", "text/plain", health ? "ok\n" : "ready\n", head);
    } else {
      respond(fd, 503, "Service Unavailable", "text/plain", why + "\n", head);
    }
  } else if (target != "/metrics") {
    respond(fd, 404, "Not Found", "text/plain",
            "not found; metrics are at /metrics, health at /healthz and /readyz\n", head);
  } else {
    respond(fd, 200, "OK", "text/plain; version=0.0.4; charset=utf-8",
            registry_.render_prometheus(), head);
  }
}

// ---- MetricsJsonlWriter ----------------------------------------------------

MetricsJsonlWriter::MetricsJsonlWriter(std::string path, const MetricsRegistry& registry,
                                       std::chrono::milliseconds interval)
    : path_(std::move(path)),
      registry_(registry),
      interval_(interval),
      start_(std::chrono::steady_clock::now()),
      out_(path_, std::ios::app) {
  if (!out_) {
    throw std::runtime_error("cannot open " + path_ + " for appending: " + std::strerror(errno));
  }
}

bool MetricsJsonlWriter::write() {
  const auto now = std::chrono::steady_clock::now();
  nlohmann::json line;
  line["time_unix_ms"] = unix_ms();
  line["elapsed_seconds"] = std::chrono::duration<double>(now - start_).count();
  for (const MetricSample& s : registry_.collect()) line[s.key()] = s.value;
  errno = 0;
  out_ << line.dump() << '\n';
  out_.flush();
  last_ = now;
  wrote_ = true;
  if (!out_) {
    ++lines_lost_;
    last_error_ = "cannot write to " + path_ + ": " +
                  (errno != 0 ? std::string(std::strerror(errno)) : std::string("write failed")) +
                  " (disk full?)";
    out_.clear();  // try again at the next line
    return false;
  }
  return true;
}

bool MetricsJsonlWriter::maybe_write() {
  if (wrote_ && std::chrono::steady_clock::now() - last_ < interval_) return false;
  return write();
}

}  // namespace freefloat::metrics
