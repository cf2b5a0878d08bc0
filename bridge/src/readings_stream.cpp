#include "freefloat/bridge/readings_stream.hpp"

#include "freefloat/bridge/disturbance.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace freefloat::bridge {

std::string readings_datagram(std::span<const TimedReading> batch) {
  const std::string csv = readings_csv({batch.begin(), batch.end()});
  return csv.substr(csv.find('\n') + 1);
}

namespace {

std::vector<TimedReading> checked(std::vector<TimedReading> readings) {
  if (readings.empty()) throw std::invalid_argument("ReadingsStreamer: no readings to send");
  for (std::size_t i = 0; i < readings.size(); ++i) {
    if (!std::isfinite(readings[i].t) || (i > 0 && !(readings[i].t > readings[i - 1].t))) {
      throw std::invalid_argument("ReadingsStreamer: reading " + std::to_string(i) +
                                  "'s time does not follow the one before");
    }
  }
  return readings;
}

}  // namespace

ReadingsStreamer::ReadingsStreamer(UdpPeer to, std::vector<TimedReading> readings)
    : to_(to), readings_(checked(std::move(readings))), socket_("0.0.0.0", 0) {
  if (to_.address.ss_family == AF_INET6) socket_ = UdpSocket("::", 0);
  thread_ = std::thread([this] { run(); });
}

ReadingsStreamer::~ReadingsStreamer() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ReadingsStreamer::wait() {
  if (thread_.joinable()) thread_.join();
}

void ReadingsStreamer::run() {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const double t0 = readings_.front().t;
  for (std::size_t i = 0; i < readings_.size() && !stop_.load(); ++i) {
    const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(readings_[i].t - t0));
    while (!stop_.load() && Clock::now() < due) {
      std::this_thread::sleep_for(
          std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(5)));
    }
    const std::string datagram = readings_datagram(std::span(readings_).subspan(i, 1));
    try {
      socket_.send_to(
          to_, std::span(reinterpret_cast<const std::uint8_t*>(datagram.data()), datagram.size()));
      sent_.fetch_add(1);
    } catch (const std::runtime_error&) {
      // Nobody listening yet (ICMP refused): the sensor keeps its rate.
    }
  }
  done_ = true;
}

}  // namespace freefloat::bridge
