// Stream Motion packets against hand-built byte strings (testbed.md layouts).
#include "freefloat/bridge/stream_motion.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace freefloat::bridge {
namespace {

using Bytes = std::vector<std::uint8_t>;
using ::testing::HasSubstr;

void put32(Bytes& b, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(v >> s));
}
void put16(Bytes& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v >> 8));
  b.push_back(static_cast<std::uint8_t>(v));
}
// IEEE-754 bit patterns written by hand, so the test does not reuse the
// implementation's float conversion.
constexpr std::uint32_t kOne = 0x3F800000;       // 1.0f
constexpr std::uint32_t kMinusTwo = 0xC0000000;  // -2.0f
constexpr std::uint32_t kHalf = 0x3F000000;      // 0.5f
constexpr std::uint32_t k90 = 0x42B40000;        // 90.0f
constexpr std::uint32_t kNaN = 0x7FC00000;

template <std::size_t N>
Bytes vec(const std::array<std::uint8_t, N>& a) {
  return Bytes(a.begin(), a.end());
}

Bytes command_bytes(std::uint32_t seq, std::uint8_t last, std::uint32_t t0_bits = kOne) {
  Bytes b;
  put32(b, 1);    // type
  put32(b, 2);    // version
  put32(b, seq);  // sequence
  b.push_back(last);
  b.push_back(3);       // read_io_type
  put16(b, 0x0102);     // read_io_index
  put16(b, 0xFFFF);     // read_io_mask
  b.push_back(1);       // data_style joint
  b.push_back(4);       // write_io_type
  put16(b, 0x0A0B);     // write_io_index
  put16(b, 0x00F0);     // write_io_mask
  put16(b, 0x0030);     // write_io_value
  put16(b, 0);          // unused
  put32(b, t0_bits);    // target[0]
  put32(b, kMinusTwo);  // target[1]
  put32(b, kHalf);      // target[2]
  put32(b, k90);        // target[3]
  for (int i = 4; i < 9; ++i) put32(b, 0);
  return b;
}

CommandPacket command_struct(std::uint32_t seq, std::uint8_t last) {
  CommandPacket c;
  c.version = 2;
  c.sequence = seq;
  c.last_data = last;
  c.read_io_type = 3;
  c.read_io_index = 0x0102;
  c.read_io_mask = 0xFFFF;
  c.data_style = kDataStyleJoint;
  c.write_io_type = 4;
  c.write_io_index = 0x0A0B;
  c.write_io_mask = 0x00F0;
  c.write_io_value = 0x0030;
  c.target = {1.0F, -2.0F, 0.5F, 90.0F, 0, 0, 0, 0, 0};
  return c;
}

Bytes status_bytes() {
  Bytes b;
  put32(b, 0);                                                   // type
  put32(b, 3);                                                   // version
  put32(b, 0xDEADBEEF);                                          // sequence
  b.push_back(0x0F);                                             // status
  b.push_back(2);                                                // read_io_type
  put16(b, 7);                                                   // read_io_index
  put16(b, 0x00FF);                                              // read_io_mask
  put16(b, 0x0011);                                              // read_io_value
  put32(b, 123456);                                              // timestamp
  for (int i = 0; i < 9; ++i) put32(b, i == 0 ? k90 : 0);        // cartesian
  for (int i = 0; i < 9; ++i) put32(b, i == 2 ? kMinusTwo : 0);  // joint
  for (int i = 0; i < 9; ++i) put32(b, i == 8 ? kHalf : 0);      // current
  return b;
}

TEST(StreamMotion, StartAndStopAreEightBytes) {
  EXPECT_EQ(vec(encode(StartPacket{1})), (Bytes{0, 0, 0, 0, 0, 0, 0, 1}));
  EXPECT_EQ(vec(encode(StopPacket{3})), (Bytes{0, 0, 0, 2, 0, 0, 0, 3}));
  const Bytes start{0, 0, 0, 0, 0, 0, 0, 2};
  const ClientPacket p = decode_client_packet(start);
  ASSERT_TRUE(std::holds_alternative<StartPacket>(p));
  EXPECT_EQ(std::get<StartPacket>(p).version, 2U);
  const Bytes stop{0, 0, 0, 2, 0, 0, 0, 1};
  ASSERT_TRUE(std::holds_alternative<StopPacket>(decode_client_packet(stop)));
}

TEST(StreamMotion, CommandIsSixtyFourBytesByteExact) {
  const Bytes want = command_bytes(0x01020304, 1);
  ASSERT_EQ(want.size(), 64U);
  EXPECT_EQ(vec(encode(command_struct(0x01020304, 1))), want);
  const CommandPacket c = decode_command(want);
  EXPECT_EQ(c.version, 2U);
  EXPECT_EQ(c.sequence, 0x01020304U);
  EXPECT_EQ(c.last_data, 1);
  EXPECT_EQ(c.read_io_index, 0x0102);
  EXPECT_EQ(c.write_io_index, 0x0A0B);
  EXPECT_EQ(c.write_io_value, 0x0030);
  EXPECT_EQ(c.target[0], 1.0F);
  EXPECT_EQ(c.target[1], -2.0F);
  EXPECT_EQ(c.target[3], 90.0F);
}

TEST(StreamMotion, StatusIsOneHundredThirtyTwoBytesByteExact) {
  const Bytes want = status_bytes();
  ASSERT_EQ(want.size(), 132U);
  const RobotPacket rp = decode_robot_packet(want);
  ASSERT_TRUE(std::holds_alternative<StatusPacket>(rp));
  const StatusPacket s = std::get<StatusPacket>(rp);
  EXPECT_EQ(s.version, 3U);
  EXPECT_EQ(s.sequence, 0xDEADBEEFU);
  EXPECT_TRUE(s.has(kStatusReady | kStatusSysReady | kStatusInMotion | kStatusCmdReceived));
  EXPECT_EQ(s.read_io_value, 0x0011);
  EXPECT_EQ(s.timestamp_ms, 123456U);
  EXPECT_EQ(s.cartesian[0], 90.0F);
  EXPECT_EQ(s.joint[2], -2.0F);
  EXPECT_EQ(s.current[8], 0.5F);
  EXPECT_EQ(vec(encode(s)), want);
}

TEST(StreamMotion, LimitRequestAndReply) {
  Bytes req;
  put32(req, 3);
  put32(req, 1);
  put32(req, 4);
  put32(req, 2);
  ASSERT_EQ(req.size(), 16U);
  EXPECT_EQ(vec(encode(LimitRequest{1, 4, LimitKind::kJerk})), req);
  const ClientPacket p = decode_client_packet(req);
  ASSERT_TRUE(std::holds_alternative<LimitRequest>(p));
  EXPECT_EQ(std::get<LimitRequest>(p).axis, 4U);
  EXPECT_EQ(std::get<LimitRequest>(p).kind, LimitKind::kJerk);

  Bytes rep = req;
  put32(rep, k90);
  ASSERT_EQ(rep.size(), 20U);
  EXPECT_EQ(vec(encode(LimitReply{1, 4, LimitKind::kJerk, 90.0F})), rep);
  const RobotPacket r = decode_robot_packet(rep);
  ASSERT_TRUE(std::holds_alternative<LimitReply>(r));
  EXPECT_EQ(std::get<LimitReply>(r).value, 90.0F);

  // The reply layout is assumed: any other size (the echoed 16-byte request,
  // a longer reply) is refused, naming the size and the assumption.
  for (const Bytes& bad : {req, [&] {
                             Bytes longer = rep;
                             put32(longer, 0);
                             return longer;
                           }()}) {
    try {
      (void)decode_robot_packet(bad);
      ADD_FAILURE() << bad.size() << "-byte limit reply accepted";
    } catch (const ProtocolError& e) {
      EXPECT_THAT(e.what(), HasSubstr("limit reply packet: " + std::to_string(bad.size()) +
                                      " bytes, expected 20"));
      EXPECT_THAT(e.what(), HasSubstr("this layout is assumed"));
    }
  }
}

TEST(StreamMotion, AllThreeVersionsRoundTripAndOthersAreRefused) {
  for (std::uint32_t v = 1; v <= 3; ++v) {
    CommandPacket c = command_struct(9, 0);
    c.version = v;
    EXPECT_EQ(decode_command(encode(c)).version, v);
  }
  for (std::uint32_t v : {0U, 4U, 0xFFFFFFFFU}) {
    const Bytes b{0,
                  0,
                  0,
                  0,
                  static_cast<std::uint8_t>(v >> 24),
                  static_cast<std::uint8_t>(v >> 16),
                  static_cast<std::uint8_t>(v >> 8),
                  static_cast<std::uint8_t>(v)};
    try {
      decode_client_packet(b);
      ADD_FAILURE() << "version " << v << " accepted";
    } catch (const ProtocolError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("allowed 1..3"));
    }
  }
}

TEST(StreamMotion, WrongSizesTypesAndFieldsGiveClearErrors) {
  using ::testing::HasSubstr;
  auto message = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const ProtocolError& e) {
      return e.what();
    }
    return "no error";
  };
  Bytes cmd = command_bytes(1, 0);
  cmd.pop_back();
  EXPECT_THAT(message([&] { decode_client_packet(cmd); }), HasSubstr("63 bytes, expected 64"));
  EXPECT_THAT(message([&] { decode_client_packet(Bytes{0, 0}); }), HasSubstr("too short"));
  EXPECT_THAT(message([&] {
                decode_client_packet(Bytes{0, 0, 0, 9, 0, 0, 0, 1});
              }),
              HasSubstr("unknown type 9"));
  EXPECT_THAT(message([&] { decode_client_packet(command_bytes(1, 2)); }),
              HasSubstr("last_data = 2"));
  EXPECT_THAT(message([&] { decode_client_packet(command_bytes(1, 0, kNaN)); }),
              HasSubstr("target[0] is not a finite number"));
  Bytes status = status_bytes();
  status.push_back(0);
  EXPECT_THAT(message([&] { decode_robot_packet(status); }), HasSubstr("133 bytes, expected 132"));
  EXPECT_THAT(message([&] { decode_robot_packet(command_bytes(1, 0)); }),
              HasSubstr("unknown type 1"));
  Bytes req;
  put32(req, 3);
  put32(req, 1);
  put32(req, 10);
  put32(req, 0);
  EXPECT_THAT(message([&] { decode_client_packet(req); }), HasSubstr("axis 10"));
  Bytes rep;
  put32(rep, 3);
  put32(rep, 1);
  put32(rep, 1);
  put32(rep, 0);
  put32(rep, kMinusTwo);
  EXPECT_THAT(message([&] { decode_robot_packet(rep); }), HasSubstr("not a positive"));
}

}  // namespace
}  // namespace freefloat::bridge
