// Helpers shared by the bridge tests: the robot model and testbed files, and a
// raw Stream Motion client that sends exactly what a test tells it to
// (including the mistakes the simulator must catch).
#pragma once

#include "freefloat/bridge/equivalence.hpp"
#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/robot_sim.hpp"
#include "freefloat/bridge/stream_motion.hpp"
#include "freefloat/bridge/udp_socket.hpp"

#include <array>
#include <chrono>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <thread>

namespace freefloat::bridge::testing {

inline std::string source_path(const std::string& rel) {
  return std::string(FREEFLOAT_SOURCE_DIR) + "/" + rel;
}

// The shipped testbed layout and its robot's kinematics, read once.
inline const TestbedConfig& shipped_testbed() {
  static const TestbedConfig t = load_testbed_config(source_path("configs/testbed/testbed.yaml"));
  return t;
}
inline const Kinematics& shipped_kinematics() {
  static const Kinematics k(load_robot_model(robot_model_path(shipped_testbed())));
  return k;
}

inline constexpr double kDeg = std::numbers::pi / 180.0;

// Short names for the tests that use the shipped files throughout.
inline const TestbedConfig& testbed() { return shipped_testbed(); }
inline const Kinematics& kin() { return shipped_kinematics(); }

inline RobotModel m20id25() {
  return load_robot_model(source_path("configs/testbed/m20id25.yaml"));
}

inline RobotSimOptions sim_options() {
  RobotSimOptions o;
  o.model = m20id25();
  o.initial << 0.1, 0.2, -0.1, 0.3, -0.4, 0.5;
  o.servo_tau_s = 0.0;
  // 200 ms before MOTN-603: the test VM is shared and often loaded; the
  // 603 test sets its own value.
  o.missed_cycles = 25;
  return o;
}

// Waits up to `timeout` for `pred` (polled every millisecond).
template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout = std::chrono::milliseconds(2000)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

class RawClient {
 public:
  explicit RawClient(const std::string& url, std::uint32_t version = 1)
      : socket_("127.0.0.1", 0), robot_(resolve_udp_peer(url)), version_(version) {}

  template <std::size_t N>
  void send(const std::array<std::uint8_t, N>& bytes) {
    socket_.send_to(robot_, bytes);
  }
  void send_raw(std::span<const std::uint8_t> bytes) { socket_.send_to(robot_, bytes); }
  void start() { send(encode(StartPacket{version_})); }
  void stop() { send(encode(StopPacket{version_})); }

  std::optional<RobotPacket> receive(
      std::chrono::milliseconds timeout = std::chrono::milliseconds(500)) {
    std::array<std::uint8_t, 256> buf{};
    const auto n = socket_.receive(buf, timeout);
    if (!n) return std::nullopt;
    return decode_robot_packet({buf.data(), *n});
  }
  std::optional<StatusPacket> status(
      std::chrono::milliseconds timeout = std::chrono::milliseconds(500)) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const auto p = receive(std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now() + std::chrono::milliseconds(1)));
      if (p && std::holds_alternative<StatusPacket>(*p)) return std::get<StatusPacket>(*p);
    }
    return std::nullopt;
  }
  // Answers `s` with a joint command (radians, our convention).
  void command(const StatusPacket& s, const JointVector& q, bool last = false,
               std::uint32_t seq_offset = 0) {
    CommandPacket c;
    c.version = version_;
    c.sequence = s.sequence + seq_offset;
    c.last_data = last ? 1 : 0;
    const WireJoints w = to_wire(q);
    std::copy(w.begin(), w.end(), c.target.begin());
    send(encode(c));
  }

 private:
  UdpSocket socket_;
  UdpPeer robot_;
  std::uint32_t version_;
};

inline JointVector joints_of(const StatusPacket& s) {
  WireJoints w{};
  std::copy(s.joint.begin(), s.joint.end(), w.begin());
  return from_wire(w);
}

}  // namespace freefloat::bridge::testing
