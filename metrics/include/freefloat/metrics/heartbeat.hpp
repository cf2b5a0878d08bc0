// When a service's main loop last went round, for /healthz: written by the
// loop, read by the metrics server's thread (one atomic, no lock).
//
//   metrics::Heartbeat beat;            // "now" at construction
//   while (running) { beat.beat(); ... }
//   options.unhealthy = [&] { return beat.quiet_seconds() > 30 ? "stuck" : ""; };
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace freefloat::metrics {

class Heartbeat {
 public:
  Heartbeat() { beat(); }
  void beat() { last_ms_.store(now_ms(), std::memory_order_relaxed); }
  double quiet_seconds() const {
    return 1e-3 * static_cast<double>(now_ms() - last_ms_.load(std::memory_order_relaxed));
  }
  // "" while the loop went round within `limit_s`, else the reason, naming `what`.
  std::string stalled(double limit_s, const std::string& what) const {
    const double quiet = quiet_seconds();
    return quiet > limit_s
               ? what + " has not run for " + std::to_string(static_cast<int>(quiet)) + " s"
               : std::string();
  }

 private:
  static std::int64_t now_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  std::atomic<std::int64_t> last_ms_{0};
};

}  // namespace freefloat::metrics
