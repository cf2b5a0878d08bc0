// FANUC Stream Motion (option J519) packets, protocol versions 1-3, encoded
// and decoded byte-exactly (big-endian, layouts of
// ../shared/reference/testbed.md and docs/stream-motion.md).
//
//   std::array<std::uint8_t, 64> wire = encode(CommandPacket{...});
//   RobotPacket p = decode_robot_packet(bytes);           // status or limit reply
//   if (auto* s = std::get_if<StatusPacket>(&p)) use(s->joint);
//
// Decoding validates the size, the packet type, the version (1..3), the
// enumerated fields (last_data 0/1, data_style 0/1, limit axis 1..9 and
// kind 0..2) and that every float is finite; anything else throws
// ProtocolError naming the field, its value and what is allowed. Encoding
// and decoding allocate nothing.
//
// Everything is as published in testbed.md except the limit reply, whose
// layout is assumed (kLimitReplySize below).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <variant>

namespace freefloat::bridge {

class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint16_t kStreamMotionPort = 60015;  // the robot's UDP port
inline constexpr std::uint32_t kMinProtocolVersion = 1;
inline constexpr std::uint32_t kMaxProtocolVersion = 3;

inline constexpr std::size_t kStartSize = 8;
inline constexpr std::size_t kStopSize = 8;
inline constexpr std::size_t kCommandSize = 64;
inline constexpr std::size_t kStatusSize = 132;
inline constexpr std::size_t kLimitRequestSize = 16;
// ASSUMED, the one place it is defined: testbed.md gives the limit request
// (`>IIII`, 16 B) but not the controller's reply. We take the reply to be the
// request echoed plus the value, `>IIIIf` (20 B): type 3, version, axis, kind,
// limit (deg/s, deg/s^2 or deg/s^3). A reply of any other size is refused
// (ProtocolError naming the size and this assumption), never guessed at;
// check FANUC's J519 manual before probing a real controller
// (docs/stream-motion.md "Packets").
inline constexpr std::size_t kLimitReplySize = 20;
inline constexpr std::size_t kMaxPacketSize = kStatusSize;

// Packet type field. Direction disambiguates the shared values (status and
// start are both 0, limit request and reply both 3).
inline constexpr std::uint32_t kTypeStart = 0;
inline constexpr std::uint32_t kTypeCommand = 1;
inline constexpr std::uint32_t kTypeStop = 2;
inline constexpr std::uint32_t kTypeLimit = 3;
inline constexpr std::uint32_t kTypeStatus = 0;

// Status bits of StatusPacket::status.
inline constexpr std::uint8_t kStatusReady = 0x01;        // inside IBGN start: takes commands
inline constexpr std::uint8_t kStatusCmdReceived = 0x02;  // the last command was received
inline constexpr std::uint8_t kStatusSysReady = 0x04;     // system ready (servo on, no alarm)
inline constexpr std::uint8_t kStatusInMotion = 0x08;

inline constexpr std::uint8_t kDataStyleCartesian = 0;
inline constexpr std::uint8_t kDataStyleJoint = 1;

struct StartPacket {
  std::uint32_t version = 1;
};

struct StopPacket {
  std::uint32_t version = 1;
};

// PC -> robot, one per status, echoing its sequence. Joint targets in
// degrees (J3 in FANUC's convention, relative to J2), axes 7-9 unused = 0.
struct CommandPacket {
  std::uint32_t version = 1;
  std::uint32_t sequence = 0;
  std::uint8_t last_data = 0;  // 1 on the last command of a motion
  std::uint8_t read_io_type = 0;
  std::uint16_t read_io_index = 0;
  std::uint16_t read_io_mask = 0;
  std::uint8_t data_style = kDataStyleJoint;
  std::uint8_t write_io_type = 0;
  std::uint16_t write_io_index = 0;
  std::uint16_t write_io_mask = 0;
  std::uint16_t write_io_value = 0;
  std::uint16_t unused = 0;
  std::array<float, 9> target{};
};

// Robot -> PC, every controller cycle.
struct StatusPacket {
  std::uint32_t version = 1;
  std::uint32_t sequence = 0;
  std::uint8_t status = 0;  // kStatus* bits
  std::uint8_t read_io_type = 0;
  std::uint16_t read_io_index = 0;
  std::uint16_t read_io_mask = 0;
  std::uint16_t read_io_value = 0;
  std::uint32_t timestamp_ms = 0;
  std::array<float, 9> cartesian{};  // x, y, z (mm), w, p, r (deg), ext axes
  std::array<float, 9> joint{};      // degrees, FANUC convention (J3 relative to J2)
  std::array<float, 9> current{};    // motor current (A)

  bool has(std::uint8_t bits) const { return (status & bits) == bits; }
};

enum class LimitKind : std::uint32_t { kVelocity = 0, kAcceleration = 1, kJerk = 2 };
const char* to_string(LimitKind kind);

struct LimitRequest {
  std::uint32_t version = 1;
  std::uint32_t axis = 1;  // 1..9
  LimitKind kind = LimitKind::kVelocity;
};

struct LimitReply {
  std::uint32_t version = 1;
  std::uint32_t axis = 1;
  LimitKind kind = LimitKind::kVelocity;
  float value = 0.0F;  // deg/s, deg/s^2 or deg/s^3
};

std::array<std::uint8_t, kStartSize> encode(const StartPacket& p);
std::array<std::uint8_t, kStopSize> encode(const StopPacket& p);
std::array<std::uint8_t, kCommandSize> encode(const CommandPacket& p);
std::array<std::uint8_t, kStatusSize> encode(const StatusPacket& p);
std::array<std::uint8_t, kLimitRequestSize> encode(const LimitRequest& p);
std::array<std::uint8_t, kLimitReplySize> encode(const LimitReply& p);

// What a controller receives (decoded by the robot simulator).
using ClientPacket = std::variant<StartPacket, StopPacket, CommandPacket, LimitRequest>;
// What a client receives.
using RobotPacket = std::variant<StatusPacket, LimitReply>;

// Throw ProtocolError for a packet of the wrong size, type or version, an
// enumerated field out of range or a non-finite float.
ClientPacket decode_client_packet(std::span<const std::uint8_t> bytes);
RobotPacket decode_robot_packet(std::span<const std::uint8_t> bytes);
StatusPacket decode_status(std::span<const std::uint8_t> bytes);
CommandPacket decode_command(std::span<const std::uint8_t> bytes);

}  // namespace freefloat::bridge
