// Metrics of the cluster services: a registry of counters and gauges (with
// labelled families), rendered in the Prometheus text exposition format
// (version 0.0.4), served over HTTP, and appended to metrics.jsonl.
//
//   MetricsRegistry m;
//   Counter& updates = m.counter("freefloat_learner_updates_total", "Learner updates applied.");
//   Counter& nan = m.counter("freefloat_learner_transitions_rejected_total",
//                            "Transitions refused at ingest, by reason.", {{"reason",
//                            "non_finite"}});
//   Gauge& seen = m.gauge("freefloat_learner_actor_last_seen_seconds",
//                         "Unix time of the last batch from each actor.", {{"actor", "3"}});
//   updates.inc();  nan.inc(256);  seen.set(now);              // lock-free, any thread
//   MetricsHttpServer http(m);                                 // GET http://127.0.0.1:PORT/metrics
//   MetricsJsonlWriter jsonl("runs/r1/metrics.jsonl", m, std::chrono::seconds(10));
//   jsonl.maybe_write();                                       // from the service loop
//
// Names follow the Prometheus conventions: [a-zA-Z_:][a-zA-Z0-9_:]*, counters
// end in _total, base units in the name (_seconds, _bytes). Registration
// checks them and throws std::invalid_argument naming the offender.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

namespace freefloat::metrics {

using Labels = std::vector<std::pair<std::string, std::string>>;

// Monotonic count. inc() is lock-free; a negative increment throws.
class Counter {
 public:
  void inc(double by = 1.0);
  double value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> value_{0.0};
};

// A value that goes up and down (replay size, weight version, last-seen time).
class Gauge {
 public:
  void set(double v) { value_.store(v, std::memory_order_relaxed); }
  void inc(double by = 1.0) { value_.fetch_add(by, std::memory_order_relaxed); }
  void dec(double by = 1.0) { value_.fetch_sub(by, std::memory_order_relaxed); }
  double value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> value_{0.0};
};

enum class MetricType { kCounter, kGauge };

// One sample: a metric name with its labels and current value.
struct MetricSample {
  std::string name;
  Labels labels;
  MetricType type;
  double value;
  // `name` or `name{k="v",...}` (label values escaped as in the exposition format).
  std::string key() const;
};

// Thread-safe. References returned stay valid for the registry's lifetime,
// or until remove() drops that series.
class MetricsRegistry {
 public:
  // Returns the existing metric for the same name and labels. Throws
  // std::invalid_argument for an invalid name or label name, a counter not
  // ending in _total, a name already registered with another type or help,
  // or a family whose label names differ from its first member's.
  Counter& counter(std::string_view name, std::string_view help, const Labels& labels = {});
  Gauge& gauge(std::string_view name, std::string_view help, const Labels& labels = {});
  // Drops one labelled series (a peer that is gone, so per-peer series stay
  // bounded); references to it become invalid. Whether it was there.
  bool remove(std::string_view name, const Labels& labels);

  // The Prometheus text exposition (# HELP, # TYPE, samples), families sorted by name.
  std::string render_prometheus() const;
  std::vector<MetricSample> collect() const;

 private:
  struct Child {
    Labels labels;
    std::unique_ptr<Counter> counter;
    std::unique_ptr<Gauge> gauge;
  };
  struct Family {
    MetricType type;
    std::string help;
    std::vector<std::string> label_names;
    std::map<std::string, Child> children;  // keyed by rendered labels
  };
  Child& child(std::string_view name, std::string_view help, const Labels& labels, MetricType type);
  mutable std::mutex mutex_;
  std::map<std::string, Family, std::less<>> families_;
};

struct MetricsServerOptions {
  std::string host = "127.0.0.1";                // an IPv4 or IPv6 literal, or "localhost"
  std::uint16_t port = 0;                        // 0: an ephemeral port (see port())
  bool allow_remote = false;                     // permit a non-loopback host
  std::size_t max_request_bytes = 8192;          // request line + headers
  std::chrono::milliseconds read_timeout{2000};  // per connection
  // GET /healthz: 200 "ok" when this returns an empty string (or is unset:
  // the process serves), 503 with the returned reason otherwise. Called on
  // the server's thread: it must only read what is safe to read there.
  std::function<std::string()> unhealthy;
  // GET /readyz likewise: 200 "ready" when this returns an empty string (or
  // is unset), 503 with what it waits for otherwise.
  std::function<std::string()> not_ready;
};

// A minimal HTTP/1.1 server on its own thread: GET (or HEAD) /metrics gives
// 200 with the exposition (Content-Type: text/plain; version=0.0.4); /healthz
// 200 "ok" or 503 with the reason (MetricsServerOptions::unhealthy); /readyz
// 200 "ready" or 503 with what it waits for (not_ready); any other
// path 404; another method 405; a request over max_request_bytes 431; an
// unparseable one 400. One connection at a time, then closed (Connection:
// close): a client that stalls delays others by at most read_timeout.
// Throws std::runtime_error (naming the address) if it cannot listen.
class MetricsHttpServer {
 public:
  explicit MetricsHttpServer(const MetricsRegistry& registry, MetricsServerOptions options = {});
  ~MetricsHttpServer();
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

  std::uint16_t port() const { return port_; }
  std::string url() const;  // http://HOST:PORT/metrics
  std::uint64_t requests() const { return requests_.load(); }

 private:
  void run();
  void serve(int fd);
  const MetricsRegistry& registry_;
  MetricsServerOptions options_;
  int listen_fd_ = -1;
  int wake_fd_[2] = {-1, -1};
  std::uint16_t port_ = 0;
  std::atomic<std::uint64_t> requests_{0};
  std::thread thread_;
};

// Appends one JSON object per line to a file (metrics.jsonl in the run
// directory): {"time_unix_ms": ..., "elapsed_seconds": ..., "<key>": value, ...}
// with MetricSample::key() as keys, so lines match the /metrics names.
class MetricsJsonlWriter {
 public:
  // Opens (creates) `path` for appending; throws std::runtime_error naming it.
  MetricsJsonlWriter(std::string path, const MetricsRegistry& registry,
                     std::chrono::milliseconds interval = std::chrono::seconds(10));
  // Appends a line now and flushes it; returns false when the write failed
  // (a full disk): the line is lost and counted, nothing throws, and the
  // next write tries again. Metrics must never stop what they measure.
  bool write();
  // write() if `interval` has passed since the last line (or none was
  // written yet); returns whether it wrote.
  bool maybe_write();
  // Lines that could not be written, and why the newest one failed.
  std::uint64_t lines_lost() const { return lines_lost_; }
  const std::string& last_error() const { return last_error_; }

 private:
  std::string path_;
  const MetricsRegistry& registry_;
  std::chrono::milliseconds interval_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_{};
  bool wrote_ = false;
  std::uint64_t lines_lost_ = 0;
  std::string last_error_;
  std::ofstream out_;
};

}  // namespace freefloat::metrics
