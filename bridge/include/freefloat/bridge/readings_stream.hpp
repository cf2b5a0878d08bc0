// Robot B's F/T readings as a UDP stream, the form `bridge serve
// --readings-udp` takes (docs/bridge.md "Live readings in bridge serve"):
// each datagram one batch, one reading per line as the rows of READINGS.csv
// without the header (t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm).
//
//   ReadingsStreamer s(resolve_udp_peer("udp://127.0.0.1:5591"), readings_of(motion, payload,
//   250)); s.wait();   // reading i leaves at start + (t_i - t_0), one per datagram
//
// The robot simulator uses it to play a scripted push's readings
// (`robot-sim --readings-to`), so the sensor loop runs end to end here.
#pragma once

#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/udp_socket.hpp"

#include <atomic>
#include <cstddef>
#include <functional>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::bridge {

// The datagram of a batch of readings (lines as readings_csv writes its rows).
std::string readings_datagram(std::span<const TimedReading> batch);

class ReadingsStreamer {
 public:
  // Starts sending at once, from an ephemeral local port. Throws
  // std::invalid_argument for no readings or times that do not increase.
  ReadingsStreamer(UdpPeer to, std::vector<TimedReading> readings);
  ~ReadingsStreamer();  // stops sending and joins
  ReadingsStreamer(const ReadingsStreamer&) = delete;
  ReadingsStreamer& operator=(const ReadingsStreamer&) = delete;

  void wait();  // until every reading was sent (or stop)
  bool done() const { return done_.load(); }
  std::size_t sent() const { return sent_.load(); }

 private:
  void run();

  UdpPeer to_;
  std::vector<TimedReading> readings_;
  UdpSocket socket_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> done_{false};
  std::atomic<std::size_t> sent_{0};
  std::thread thread_;
};

}  // namespace freefloat::bridge
