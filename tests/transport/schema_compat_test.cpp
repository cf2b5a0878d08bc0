// Wire compatibility of fields added within a schema version
// (docs/protocol.md, "Versioning"): EpisodeSummary.diverged (field 9) is read
// by a reader built from the schema before it (a DynamicMessage of the same
// message without that field) and vice versa.
#include "freefloat/proto/cluster.pb.h"
#include "freefloat/transport/codec.hpp"

#include "test_frames.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/unknown_field_set.h>
#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace freefloat::transport {
namespace {

namespace pb = google::protobuf;

// proto::EpisodeSummary as schema 2 had it before `diverged` was added.
class OldEpisodeSummary {
 public:
  OldEpisodeSummary() {
    pb::FileDescriptorProto file;
    file.set_name("old_episode_summary.proto");
    file.set_package("old");
    file.set_syntax("proto3");
    pb::DescriptorProto* message = file.add_message_type();
    proto::EpisodeSummary::descriptor()->CopyTo(message);
    for (int i = 0; i < message->field_size(); ++i) {
      if (message->field(i).name() == "diverged") {
        message->mutable_field()->DeleteSubrange(i, 1);
        break;
      }
    }
    file_ = pool_.BuildFile(file);
    descriptor_ = file_ ? file_->FindMessageTypeByName("EpisodeSummary") : nullptr;
  }
  const pb::Descriptor* descriptor() const { return descriptor_; }
  std::unique_ptr<pb::Message> make() {
    return std::unique_ptr<pb::Message>(factory_.GetPrototype(descriptor_)->New());
  }

 private:
  pb::DescriptorPool pool_;
  const pb::FileDescriptor* file_ = nullptr;
  const pb::Descriptor* descriptor_ = nullptr;
  pb::DynamicMessageFactory factory_;
};

TEST(SchemaCompat, OldReaderSkipsDivergedAndKeepsEveryOtherField) {
  OldEpisodeSummary old;
  ASSERT_NE(old.descriptor(), nullptr);
  ASSERT_EQ(old.descriptor()->FindFieldByName("diverged"), nullptr);
  ASSERT_NE(old.descriptor()->FindFieldByName("capture_avoid"), nullptr);

  proto::EpisodeSummary current;
  current.set_episode_return(-3.5);
  current.set_length(3);
  current.set_success(false);
  current.set_min_distance_m(0.75f);
  current.set_env_index(2);
  current.set_diverged(true);
  const std::string bytes = current.SerializeAsString();

  auto reader = old.make();
  ASSERT_TRUE(reader->ParseFromString(bytes));
  const pb::Reflection* r = reader->GetReflection();
  const pb::Descriptor* d = old.descriptor();
  EXPECT_DOUBLE_EQ(r->GetDouble(*reader, d->FindFieldByName("episode_return")), -3.5);
  EXPECT_EQ(r->GetUInt32(*reader, d->FindFieldByName("length")), 3u);
  EXPECT_FLOAT_EQ(r->GetFloat(*reader, d->FindFieldByName("min_distance_m")), 0.75f);
  EXPECT_EQ(r->GetUInt32(*reader, d->FindFieldByName("env_index")), 2u);
  const pb::UnknownFieldSet& unknown = r->GetUnknownFields(*reader);
  ASSERT_EQ(unknown.field_count(), 1);
  EXPECT_EQ(unknown.field(0).number(), 9);
  EXPECT_EQ(unknown.field(0).varint(), 1u);
}

TEST(SchemaCompat, NewReaderOfAnOldSummaryReadsDivergedAsFalse) {
  OldEpisodeSummary old;
  ASSERT_NE(old.descriptor(), nullptr);
  auto writer = old.make();
  const pb::Reflection* r = writer->GetReflection();
  const pb::Descriptor* d = old.descriptor();
  r->SetUInt32(writer.get(), d->FindFieldByName("length"), 400);
  r->SetBool(writer.get(), d->FindFieldByName("success"), true);
  r->SetBool(writer.get(), d->FindFieldByName("capture_avoid"), true);
  proto::EpisodeSummary current;
  ASSERT_TRUE(current.ParseFromString(writer->SerializeAsString()));
  EXPECT_EQ(current.length(), 400u);
  EXPECT_TRUE(current.success());
  EXPECT_TRUE(current.capture_avoid());
  EXPECT_FALSE(current.diverged());
}

// Through the ingest codec: a batch from an actor that does not set the
// field (an older build) and one that does both pass the learner's checks.
TEST(SchemaCompat, BatchesWithAndWithoutDivergedPassTheDecoder) {
  const Expectations e = testing::test_expectations();
  for (const bool diverged : {false, true}) {
    proto::TransitionBatch b = testing::valid_batch(e, 4);
    proto::EpisodeSummary* s = b.add_episodes();
    s->set_length(3);
    if (diverged) s->set_diverged(true);
    proto::TransitionBatch out;
    const Status st = decode_batch(encode(b), e, out);
    ASSERT_TRUE(st.ok()) << st.detail();
    ASSERT_EQ(out.episodes_size(), b.episodes_size());
    EXPECT_EQ(out.episodes(out.episodes_size() - 1).diverged(), diverged);
  }
}

}  // namespace
}  // namespace freefloat::transport
