// common/raw_dds.h and common/topic_catalogue.h with real Fast DDS participants: raw and typed
// endpoints of one topic match and exchange the same bytes both ways; discovery reports a writer's
// topic, type and QoS; the catalogue holds every topic of common/topics.h with its IDL.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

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
