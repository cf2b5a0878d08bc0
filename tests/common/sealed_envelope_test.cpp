// The integrity layer of snapshots and checkpoints: SHA-256 against the FIPS
// 180-4 vectors, and seal / check_seal on an envelope-shaped type.
#include "freefloat/common/sealed_envelope.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

namespace freefloat::common {
namespace {

TEST(Sha256, MatchesFipsVectors) {
  EXPECT_EQ(to_hex(sha256("")), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(to_hex(sha256("abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(to_hex(sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(to_hex(sha256(std::string(1000000, 'a'))),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// The accessors seal() and check_seal() use, as protoc generates them.
struct FakeEnvelope {
  std::string magic_, sha_, payload_;
  std::uint32_t version_ = 0;
  std::uint64_t size_ = 0;
  void set_magic(std::string m) { magic_ = std::move(m); }
  void set_format_version(std::uint32_t v) { version_ = v; }
  void set_payload_size(std::uint64_t n) { size_ = n; }
  void set_payload_sha256(std::string h) { sha_ = std::move(h); }
  void set_payload(std::string p) { payload_ = std::move(p); }
  const std::string& payload() const { return payload_; }
  std::uint64_t payload_size() const { return size_; }
  const std::string& payload_sha256() const { return sha_; }
};

TEST(SealedEnvelope, SealRecordsSizeAndHashAndCheckTellsCutFromChanged) {
  FakeEnvelope e;
  seal(e, "freefloat.test", 3, "payload bytes");
  EXPECT_EQ(e.magic_, "freefloat.test");
  EXPECT_EQ(e.version_, 3u);
  EXPECT_EQ(e.size_, 13u);
  EXPECT_EQ(e.sha_, sha256("payload bytes"));
  EXPECT_EQ(check_seal(e), SealCheck::kIntact);
  FakeEnvelope cut = e;
  cut.payload_.pop_back();
  EXPECT_EQ(check_seal(cut), SealCheck::kTruncated);
  FakeEnvelope changed = e;
  changed.payload_[0] = 'P';
  EXPECT_EQ(check_seal(changed), SealCheck::kModified);
}

}  // namespace
}  // namespace freefloat::common
