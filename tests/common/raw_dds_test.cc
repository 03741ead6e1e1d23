// common/raw_dds.h and common/topic_catalogue.h with real Fast DDS participants: raw and typed
// endpoints of one topic match and exchange the same bytes both ways; discovery reports a writer's
// topic, type and QoS; the catalogue holds every topic of common/topics.h with its IDL.
#include <gtest/gtest.h>

#include <fastcdr/exceptions/BadParamException.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <mutex>

#include "common/raw_dds.h"
#include "common/topic_catalogue.h"
#include "common/topics.h"
#include "idl/idl_schemas.h"
#include "tests/support/test_support.h"

namespace asparagus::dds {
namespace {

using namespace std::chrono_literals;
using testing::Latch;
using testing::LoadSourceProfiles;
using testing::TestDomainId;
using testing::WaitUntil;

asparagus_msgs::msg::HarvestTarget Target(uint64_t id) {
  asparagus_msgs::msg::HarvestTarget t;
  t.header().stamp().sec(12);
  t.header().frame_id("rig");
  t.track_id(id);
  t.decision(asparagus_msgs::msg::HarvestTarget_Constants::HARVEST);
  t.stem_length_m(0.23);
  t.base_covariance({1, 2, 3, 4});
  t.reachable(true);
  return t;
}

std::vector<uint8_t> Serialized(const asparagus_msgs::msg::HarvestTarget& t) {
  asparagus_msgs::msg::HarvestTargetPubSubType type;
  void* data = const_cast<asparagus_msgs::msg::HarvestTarget*>(&t);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(data)());
  type.serialize(data, &payload);
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

EndpointQos TargetsQos() {
  EndpointQos q;
  q.reliability = EndpointQos::Reliability::kReliable;
  q.durability = EndpointQos::Durability::kTransientLocal;
  q.depth = 256;
  return q;
}

TEST(RawDdsTest, ATypedWritersSampleArrivesAsItsSerializedBytes) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  Participant typed(domain, "typed"), raw(domain, "raw");
  Latch<std::pair<std::vector<uint8_t>, RawSampleInfo>> got;
  RawReader reader(raw, topics::HarvestTargets::kName, "asparagus_msgs::msg::dds_::HarvestTarget_", TargetsQos(),
                   [&](RawSample&& s, const RawSampleInfo& info) { got.Set({s.bytes, info}); });
  Writer<topics::HarvestTargets> writer(typed);
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() == 1 && reader.MatchedWriters() == 1; }, 10s));
  const TimeNs before = WallClockNow();
  ASSERT_TRUE(writer.Write(Target(77)));
  std::pair<std::vector<uint8_t>, RawSampleInfo> sample;
  ASSERT_TRUE(got.WaitFor(10s, &sample));
  // Within one process the sample is handed over as serialized; through a transport its DATA
  // submessage pads it with zeros to a multiple of 4 bytes (tests/recording checks that case).
  EXPECT_EQ(sample.first, Serialized(Target(77)));
  EXPECT_EQ(sample.first[1], 0x01);  // CDR, little endian
  EXPECT_EQ(sample.second.sequence_number, 1u);
  EXPECT_GE(sample.second.source_time_ns, before - kNsPerSecond);
  EXPECT_GE(sample.second.reception_time_ns, sample.second.source_time_ns);
}

TEST(RawDdsTest, RawBytesArriveAtATypedReaderAsTheSample) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  Participant typed(domain, "typed"), raw(domain, "raw");
  Latch<asparagus_msgs::msg::HarvestTarget> got;
  Reader<topics::HarvestTargets> reader(typed, [&](const auto& t, const auto&) { got.Set(t); });
  RawWriter writer(raw, topics::HarvestTargets::kName, "asparagus_msgs::msg::dds_::HarvestTarget_", TargetsQos());
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() == 1 && reader.MatchedWriters() == 1; }, 10s));
  const std::vector<uint8_t> bytes = Serialized(Target(78));
  EXPECT_FALSE(writer.Write(bytes.data(), 3));  // shorter than its encapsulation header
  ASSERT_TRUE(writer.Write(bytes.data(), bytes.size()));
  asparagus_msgs::msg::HarvestTarget t;
  ASSERT_TRUE(got.WaitFor(10s, &t));
  EXPECT_TRUE(t == Target(78));
  EXPECT_EQ(ToEndpointQos(writer.get()->get_qos()), TargetsQos());
}

// Bytes that do not decode (found by fuzz/msg_fuzzer): a bool byte of 2 (HarvestTarget.reachable,
// the last field) and an unknown encapsulation kind (0x0071). The generated type throws Fast CDR's
// BadParamException from deserialize; the checked one refuses them.
std::vector<uint8_t> WithBadBool(uint64_t id) {
  std::vector<uint8_t> bytes = Serialized(Target(id));
  bytes.back() = 2;
  return bytes;
}
std::vector<uint8_t> WithBadEncapsulation(uint64_t id) {
  std::vector<uint8_t> bytes = Serialized(Target(id));
  bytes[1] = 0x71;
  return bytes;
}

bool Deserialize(eprosima::fastdds::dds::TopicDataType& type, std::vector<uint8_t> bytes,
                 asparagus_msgs::msg::HarvestTarget* out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<uint32_t>(bytes.size());
  return type.deserialize(&payload, out);
}

TEST(CheckedPubSubTypeTest, RefusesBytesThatDoNotDecodeWhereTheGeneratedTypeThrows) {
  asparagus_msgs::msg::HarvestTargetPubSubType generated;
  CheckedPubSubType<asparagus_msgs::msg::HarvestTargetPubSubType> checked;
  asparagus_msgs::msg::HarvestTarget t;
  EXPECT_THROW(Deserialize(generated, WithBadBool(1), &t), eprosima::fastcdr::exception::BadParamException);
  EXPECT_THROW(Deserialize(generated, WithBadEncapsulation(1), &t), eprosima::fastcdr::exception::BadParamException);
  EXPECT_FALSE(Deserialize(checked, WithBadBool(1), &t));
  EXPECT_FALSE(Deserialize(checked, WithBadEncapsulation(1), &t));
  ASSERT_TRUE(Deserialize(checked, Serialized(Target(5)), &t));
  EXPECT_EQ(t.track_id(), 5u);
  EXPECT_FALSE(Deserialize(checked, {0, 1, 0, 0, 9}, &t));  // too short: refused by the generated code too
}

// The same bytes from another participant: the typed reader drops them and reads on. Before, Fast
// CDR's exception escaped from take_next_sample through Fast DDS (here, in one process, out of the
// raw writer's Write; from another process it would reach the middleware's receive thread).
TEST(RawDdsTest, ATypedReaderDropsBytesThatDoNotDecodeAndReadsOn) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  Participant typed(domain, "typed"), raw(domain, "raw");
  std::mutex mutex;
  std::vector<uint64_t> ids;
  Reader<topics::HarvestTargets> reader(typed, [&](const auto& t, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    ids.push_back(t.track_id());
  });
  RawWriter writer(raw, topics::HarvestTargets::kName, "asparagus_msgs::msg::dds_::HarvestTarget_", TargetsQos());
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() == 1 && reader.MatchedWriters() == 1; }, 10s));
  for (const std::vector<uint8_t>& bytes : {WithBadBool(1), WithBadEncapsulation(2), Serialized(Target(3))}) {
    ASSERT_TRUE(writer.Write(bytes.data(), bytes.size()));
  }
  ASSERT_TRUE(WaitUntil([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !ids.empty();
  }, 10s));
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(ids, std::vector<uint64_t>{3});
  EXPECT_EQ(reader.CallbackFailures(), 0u);
}

TEST(RawDdsTest, DiscoveryReportsAWritersTopicTypeAndQos) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  Latch<DiscoveredWriter> tiles;
  WriterDiscovery discovery([&](const DiscoveredWriter& w) {
    if (w.topic == topics::GroundTiles::kName) tiles.Set(w);
  });
  Participant watcher(domain, "watcher", &discovery);
  Participant node(domain, "node");
  Writer<topics::GroundTiles> writer(node);
  Writer<topics::Calibration> calibration(node);
  DiscoveredWriter w;
  ASSERT_TRUE(tiles.WaitFor(10s, &w));
  EXPECT_EQ(w.type_name, "asparagus_msgs::msg::dds_::GroundTile_");
  EXPECT_EQ(w.qos.reliability, EndpointQos::Reliability::kBestEffort);
  EXPECT_EQ(w.qos.durability, EndpointQos::Durability::kVolatile);
  ASSERT_TRUE(WaitUntil([&] { return discovery.Writers().size() == 2; }, 10s));
  for (const DiscoveredWriter& d : discovery.Writers()) {
    if (d.topic == topics::Calibration::kName) {
      EXPECT_EQ(d.qos.durability, EndpointQos::Durability::kTransientLocal);
    }
  }
  // The history is not in discovery: the profile (deploy/dds/qos.xml) has it.
  const EndpointQos profile = WriterProfileQos(watcher, "ground_tiles");
  EXPECT_EQ(profile.history, EndpointQos::History::kKeepLast);
  EXPECT_EQ(profile.depth, 2);
  EXPECT_THROW(WriterProfileQos(watcher, "no_such_profile"), DdsError);
}

TEST(RawDdsTest, ATypedParticipantRefusesRawEndpointsOfItsType) {
  LoadSourceProfiles();
  Participant p(TestDomainId(), "typed");
  Writer<topics::Diagnostics> writer(p);
  EXPECT_THROW(RawReader(p, "rt/other", "diagnostic_msgs::msg::dds_::DiagnosticArray_", EndpointQos{},
                         [](RawSample&&, const RawSampleInfo&) {}),
               DdsError);
}

TEST(TopicCatalogueTest, EveryTopicHasItsTypeProfileAndSelfContainedIdl) {
  // Every topic of common/topics.h, in its order.
  std::vector<std::string> listed;
#define ASPARAGUS_LISTED(Id, Type, name, profile) listed.push_back(name);
  ASPARAGUS_TOPICS(ASPARAGUS_LISTED)
#undef ASPARAGUS_LISTED
  std::vector<std::string> names;
  for (const CatalogueTopic& t : TopicCatalogue()) names.push_back(t.name);
  EXPECT_EQ(names, listed);
  const CatalogueTopic* tiles = FindCatalogueTopic("rt/asparagus/ground_tiles");
  ASSERT_NE(tiles, nullptr);
  EXPECT_EQ(tiles->dds_type, "asparagus_msgs::msg::dds_::GroundTile_");
  EXPECT_EQ(tiles->idl_type, "asparagus_msgs::msg::GroundTile");
  EXPECT_EQ(tiles->qos_profile, "ground_tiles");
  // The flattened text: each included type once, before its users, and no preprocessor line.
  const std::string& idl = tiles->idl_schema;
  EXPECT_EQ(idl.find('#'), std::string::npos);
  const size_t time = idl.find("struct Time {"), header = idl.find("struct Header {"), tile = idl.find("struct GroundTile {");
  ASSERT_NE(time, std::string::npos);
  EXPECT_LT(time, header);
  EXPECT_LT(header, tile);
  EXPECT_EQ(idl.find("struct Time {", time + 1), std::string::npos);
  EXPECT_NE(idl.find("sequence<asparagus_msgs::msg::PixelSpan> seen;"), std::string::npos);
  EXPECT_EQ(FindCatalogueTopic("rt/diagnostics")->idl_type, "diagnostic_msgs::msg::DiagnosticArray");
  EXPECT_EQ(FindCatalogueTopic("rt/unknown"), nullptr);
  // Every .idl file of idl/ is there, not only those of topics.
  size_t files = 0;
  for (const auto& f : std::filesystem::recursive_directory_iterator(ASPARAGUS_SOURCE_DIR "/idl")) {
    files += f.path().extension() == ".idl";
  }
  EXPECT_EQ(idl::IdlSchemas().size(), files);
  EXPECT_GE(files, 24u);
  EXPECT_EQ(IdlTypeName("sensor_msgs::msg::dds_::Image_"), "sensor_msgs::msg::Image");
  EXPECT_EQ(IdlTypeName("Plain"), "Plain");
}

}  // namespace
}  // namespace asparagus::dds
