#include "freefloat/bridge/stream_motion.hpp"

#include <bit>
#include <cmath>
#include <string>

namespace freefloat::bridge {
namespace {

// Big-endian writer/reader over a fixed buffer; the layouts are short and
// fixed, so a cursor is clearer than offsets scattered through the code.
class Writer {
 public:
  explicit Writer(std::span<std::uint8_t> out) : out_(out) {}
  void u8(std::uint8_t v) { out_[pos_++] = v; }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v >> 8));
    u8(static_cast<std::uint8_t>(v));
  }
  void u32(std::uint32_t v) {
    u16(static_cast<std::uint16_t>(v >> 16));
    u16(static_cast<std::uint16_t>(v));
  }
  void f32(float v) { u32(std::bit_cast<std::uint32_t>(v)); }
  template <std::size_t N>
  void f32s(const std::array<float, N>& v) {
    for (float x : v) f32(x);
  }
  std::size_t pos() const { return pos_; }

 private:
  std::span<std::uint8_t> out_;
  std::size_t pos_ = 0;
};

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> in) : in_(in) {}
  std::uint8_t u8() { return in_[pos_++]; }
  std::uint16_t u16() {
    const auto hi = static_cast<std::uint16_t>(u8());
    return static_cast<std::uint16_t>((hi << 8) | u8());
  }
  std::uint32_t u32() {
    const std::uint32_t hi = u16();
    return (hi << 16) | u16();
  }
  float f32() { return std::bit_cast<float>(u32()); }
  template <std::size_t N>
  void f32s(std::array<float, N>& v, const char* packet, const char* field) {
    for (std::size_t i = 0; i < N; ++i) {
      v[i] = f32();
      if (!std::isfinite(v[i])) {
        throw ProtocolError(std::string(packet) + " packet: " + field + "[" + std::to_string(i) +
                            "] is not a finite number (" + std::to_string(v[i]) + ")");
      }
    }
  }

 private:
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
};

std::uint32_t peek_u32(std::span<const std::uint8_t> b, std::size_t at) {
  return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) |
         (std::uint32_t{b[at + 2]} << 8) | std::uint32_t{b[at + 3]};
}

std::uint32_t checked_version(std::uint32_t v, const char* packet) {
  if (v < kMinProtocolVersion || v > kMaxProtocolVersion) {
    throw ProtocolError(std::string(packet) + " packet: protocol version " + std::to_string(v) +
                        " is not supported (allowed 1..3)");
  }
  return v;
}

void check_size(std::span<const std::uint8_t> b, std::size_t want, const char* packet) {
  if (b.size() != want) {
    throw ProtocolError(std::string(packet) + " packet: " + std::to_string(b.size()) +
                        " bytes, expected " + std::to_string(want));
  }
}

void check_type(std::uint32_t type, std::uint32_t want, const char* packet) {
  if (type != want) {
    throw ProtocolError(std::string(packet) + " packet: type " + std::to_string(type) +
                        ", expected " + std::to_string(want));
  }
}

LimitKind checked_kind(std::uint32_t k, const char* packet) {
  if (k > 2) {
    throw ProtocolError(std::string(packet) + " packet: limit kind " + std::to_string(k) +
                        " is not one of 0 (velocity), 1 (acceleration), 2 (jerk)");
  }
  return static_cast<LimitKind>(k);
}

std::uint32_t checked_axis(std::uint32_t a, const char* packet) {
  if (a < 1 || a > 9) {
    throw ProtocolError(std::string(packet) + " packet: axis " + std::to_string(a) +
                        " is out of range (allowed 1..9)");
  }
  return a;
}

std::uint8_t checked_flag(std::uint8_t v, const char* packet, const char* field) {
  if (v > 1) {
    throw ProtocolError(std::string(packet) + " packet: " + field + " = " + std::to_string(v) +
                        " (allowed 0 or 1)");
  }
  return v;
}

StartPacket decode_start_stop(std::span<const std::uint8_t> b, std::uint32_t type,
                              const char* name) {
  check_size(b, kStartSize, name);
  Reader r(b);
  check_type(r.u32(), type, name);
  return StartPacket{checked_version(r.u32(), name)};
}

LimitRequest decode_limit_request(std::span<const std::uint8_t> b) {
  const char* name = "limit request";
  check_size(b, kLimitRequestSize, name);
  Reader r(b);
  check_type(r.u32(), kTypeLimit, name);
  LimitRequest p;
  p.version = checked_version(r.u32(), name);
  p.axis = checked_axis(r.u32(), name);
  p.kind = checked_kind(r.u32(), name);
  return p;
}

LimitReply decode_limit_reply(std::span<const std::uint8_t> b) {
  const char* name = "limit reply";
  if (b.size() != kLimitReplySize) {
    throw ProtocolError("limit reply packet: " + std::to_string(b.size()) + " bytes, expected " +
                        std::to_string(kLimitReplySize) +
                        " (>IIIIf: type, version, axis, kind, value; this layout is assumed, "
                        "testbed.md defines only the request: check the controller's J519 "
                        "manual, docs/stream-motion.md)");
  }
  Reader r(b);
  check_type(r.u32(), kTypeLimit, name);
  LimitReply p;
  p.version = checked_version(r.u32(), name);
  p.axis = checked_axis(r.u32(), name);
  p.kind = checked_kind(r.u32(), name);
  p.value = r.f32();
  if (!std::isfinite(p.value) || p.value <= 0.0F) {
    throw ProtocolError("limit reply packet: axis " + std::to_string(p.axis) + " " +
                        to_string(p.kind) + " limit " + std::to_string(p.value) +
                        " is not a positive finite number");
  }
  return p;
}

}  // namespace

const char* to_string(LimitKind kind) {
  switch (kind) {
    case LimitKind::kVelocity:
      return "velocity";
    case LimitKind::kAcceleration:
      return "acceleration";
    case LimitKind::kJerk:
      return "jerk";
  }
  return "unknown";
}

std::array<std::uint8_t, kStartSize> encode(const StartPacket& p) {
  std::array<std::uint8_t, kStartSize> out{};
  Writer w(out);
  w.u32(kTypeStart);
  w.u32(p.version);
  return out;
}

std::array<std::uint8_t, kStopSize> encode(const StopPacket& p) {
  std::array<std::uint8_t, kStopSize> out{};
  Writer w(out);
  w.u32(kTypeStop);
  w.u32(p.version);
  return out;
}

std::array<std::uint8_t, kCommandSize> encode(const CommandPacket& p) {
  std::array<std::uint8_t, kCommandSize> out{};
  Writer w(out);
  w.u32(kTypeCommand);
  w.u32(p.version);
  w.u32(p.sequence);
  w.u8(p.last_data);
  w.u8(p.read_io_type);
  w.u16(p.read_io_index);
  w.u16(p.read_io_mask);
  w.u8(p.data_style);
  w.u8(p.write_io_type);
  w.u16(p.write_io_index);
  w.u16(p.write_io_mask);
  w.u16(p.write_io_value);
  w.u16(p.unused);
  w.f32s(p.target);
  return out;
}

std::array<std::uint8_t, kStatusSize> encode(const StatusPacket& p) {
  std::array<std::uint8_t, kStatusSize> out{};
  Writer w(out);
  w.u32(kTypeStatus);
  w.u32(p.version);
  w.u32(p.sequence);
  w.u8(p.status);
  w.u8(p.read_io_type);
  w.u16(p.read_io_index);
  w.u16(p.read_io_mask);
  w.u16(p.read_io_value);
  w.u32(p.timestamp_ms);
  w.f32s(p.cartesian);
  w.f32s(p.joint);
  w.f32s(p.current);
  return out;
}

std::array<std::uint8_t, kLimitRequestSize> encode(const LimitRequest& p) {
  std::array<std::uint8_t, kLimitRequestSize> out{};
  Writer w(out);
  w.u32(kTypeLimit);
  w.u32(p.version);
  w.u32(p.axis);
  w.u32(static_cast<std::uint32_t>(p.kind));
  return out;
}

std::array<std::uint8_t, kLimitReplySize> encode(const LimitReply& p) {
  std::array<std::uint8_t, kLimitReplySize> out{};
  Writer w(out);
  w.u32(kTypeLimit);
  w.u32(p.version);
  w.u32(p.axis);
  w.u32(static_cast<std::uint32_t>(p.kind));
  w.f32(p.value);
  return out;
}

CommandPacket decode_command(std::span<const std::uint8_t> b) {
  const char* name = "command";
  check_size(b, kCommandSize, name);
  Reader r(b);
  check_type(r.u32(), kTypeCommand, name);
  CommandPacket p;
  p.version = checked_version(r.u32(), name);
  p.sequence = r.u32();
  p.last_data = checked_flag(r.u8(), name, "last_data");
  p.read_io_type = r.u8();
  p.read_io_index = r.u16();
  p.read_io_mask = r.u16();
  p.data_style = checked_flag(r.u8(), name, "data_style");
  p.write_io_type = r.u8();
  p.write_io_index = r.u16();
  p.write_io_mask = r.u16();
  p.write_io_value = r.u16();
  p.unused = r.u16();
  r.f32s(p.target, name, "target");
  return p;
}

StatusPacket decode_status(std::span<const std::uint8_t> b) {
  const char* name = "status";
  check_size(b, kStatusSize, name);
  Reader r(b);
  check_type(r.u32(), kTypeStatus, name);
  StatusPacket p;
  p.version = checked_version(r.u32(), name);
  p.sequence = r.u32();
  p.status = r.u8();
  p.read_io_type = r.u8();
  p.read_io_index = r.u16();
  p.read_io_mask = r.u16();
  p.read_io_value = r.u16();
  p.timestamp_ms = r.u32();
  r.f32s(p.cartesian, name, "cartesian");
  r.f32s(p.joint, name, "joint");
  r.f32s(p.current, name, "current");
  return p;
}

ClientPacket decode_client_packet(std::span<const std::uint8_t> b) {
  if (b.size() < 4) {
    throw ProtocolError("client packet: " + std::to_string(b.size()) +
                        " bytes, too short for a type field (sizes 8, 16 or 64)");
  }
  const std::uint32_t type = peek_u32(b, 0);
  switch (type) {
    case kTypeStart:
      return decode_start_stop(b, kTypeStart, "start");
    case kTypeStop:
      return StopPacket{decode_start_stop(b, kTypeStop, "stop").version};
    case kTypeCommand:
      return decode_command(b);
    case kTypeLimit:
      return decode_limit_request(b);
    default:
      throw ProtocolError("client packet: unknown type " + std::to_string(type) +
                          " (allowed 0 start, 1 command, 2 stop, 3 limit request)");
  }
}

RobotPacket decode_robot_packet(std::span<const std::uint8_t> b) {
  if (b.size() < 4) {
    throw ProtocolError("robot packet: " + std::to_string(b.size()) +
                        " bytes, too short for a type field (sizes 132 or 20)");
  }
  const std::uint32_t type = peek_u32(b, 0);
  if (type == kTypeStatus) return decode_status(b);
  if (type == kTypeLimit) return decode_limit_reply(b);
  throw ProtocolError("robot packet: unknown type " + std::to_string(type) +
                      " (allowed 0 status, 3 limit reply)");
}

}  // namespace freefloat::bridge
