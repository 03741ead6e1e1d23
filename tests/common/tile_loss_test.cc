// Ground tiles between computers over a network that loses datagrams (issue 34 item 3), with the
// transport and tile profile of deploy/dds/multi_host_udp.xml: the camera's participant sends
// through Fast DDS's test transport, which drops a share of the DATA_FRAG datagrams (each one
// fragment of a tile). This process loads multi_host_udp.xml, not single_host.xml, hence its own
// executable.
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "common/dds.h"
#include "common/topics.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using testing::TestDomainId;
using testing::WaitUntil;
namespace rtps = eprosima::fastdds::rtps;

// The realtime tile profile without repairs, to show what the reliable one prevents; and no
// delivery within the process, which would pass the transport by.
constexpr const char* kTestProfiles = R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<library_settings><intraprocess_delivery>OFF</intraprocess_delivery></library_settings>
<profiles>
  <data_writer profile_name="ground_tiles_best_effort">
    <topic><historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos></topic>
    <qos><reliability><kind>BEST_EFFORT</kind></reliability></qos>
  </data_writer>
  <data_reader profile_name="ground_tiles_best_effort">
    <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
    <qos><reliability><kind>BEST_EFFORT</kind></reliability></qos>
  </data_reader>
</profiles></dds>)";

void LoadNetworkProfiles() {
  static const bool loaded = [] {
    dds::LoadProfiles({dds::SourceQosProfilesFile(), ASPARAGUS_SOURCE_DIR "/deploy/dds/multi_host_udp.xml"});
    auto* factory = dds::fdds::DomainParticipantFactory::get_instance();
    return factory->load_XML_profiles_string(kTestProfiles, std::strlen(kTestProfiles)) ==
           ReturnCode_t::RETCODE_OK;
  }();
  ASSERT_TRUE(loaded);
}

// What the test transport saw of the DATA_FRAG datagrams.
struct Drops {
  std::atomic<int> sent{0};  // dropped ones included
  std::atomic<int> dropped{0};
  std::atomic<uint32_t> longest{0};  // bytes of the longest datagram
};

// The profile's participant with its UDP transport replaced by the test transport of the same
// datagram size and buffers, which drops each DATA_FRAG datagram with probability `drop`
// (drawn from a fixed seed).
dds::fdds::DomainParticipantQos LossyQos(double drop, Drops* drops) {
  dds::fdds::DomainParticipantQos qos = dds::ProfileParticipantQos();
  const auto* udp = dynamic_cast<const rtps::UDPv4TransportDescriptor*>(qos.transport().user_transports.at(0).get());
  EXPECT_NE(udp, nullptr);
  auto lossy = std::make_shared<rtps::test_UDPv4TransportDescriptor>();
  lossy->maxMessageSize = udp->maxMessageSize;
  lossy->sendBufferSize = udp->sendBufferSize;
  lossy->receiveBufferSize = udp->receiveBufferSize;
  auto rng = std::make_shared<std::mt19937>(7);
  auto mutex = std::make_shared<std::mutex>();
  lossy->drop_data_frag_messages_filter_ = [=](eprosima::fastrtps::rtps::CDRMessage_t& message) {
    std::lock_guard<std::mutex> lock(*mutex);
    drops->longest = std::max(drops->longest.load(), message.length);
    drops->sent.fetch_add(1);
    if (std::uniform_real_distribution<double>(0, 1)(*rng) >= drop) return false;
    drops->dropped.fetch_add(1);
    return true;
  };
  qos.transport().user_transports = {lossy};
  return qos;
}

// A tile of the size of lab's (1200 x 1000 cells), its bytes a function of `k`.
asparagus_msgs::msg::GroundTile Tile(uint32_t k) {
  asparagus_msgs::msg::GroundTile t;
  t.camera_id("cam0");
  t.frame_index(k);
  t.data().resize(1200 * 1000);
  for (size_t i = 0; i < t.data().size(); ++i) t.data()[i] = static_cast<uint8_t>(i * 31 + k);
  return t;
}

struct Delivery {
  int whole = 0;                    // tiles received with every byte right
  std::vector<double> latency_ms;   // of each, from its write
};

// Writes `count` tiles from a lossy participant, each once the one before has arrived or 1 s has
// passed; the reader checks every byte.
Delivery Send(const char* profile, double drop, int count, Drops* drops) {
  const uint32_t domain = TestDomainId();
  dds::Participant camera(domain, "tile_loss_camera", LossyQos(drop, drops));
  dds::Participant fusion(domain, "tile_loss_fusion");
  std::mutex mutex;
  Delivery d;
  int received = -1;
  std::chrono::steady_clock::time_point written;
  dds::Reader<topics::GroundTiles> reader(
      fusion,
      [&](const asparagus_msgs::msg::GroundTile& m, const dds::fdds::SampleInfo&) {
        std::lock_guard<std::mutex> lock(mutex);
        received = static_cast<int>(m.frame_index());
        if (m.data() != Tile(m.frame_index()).data()) return;
        ++d.whole;
        d.latency_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - written).count());
      },
      profile);
  dds::Writer<topics::GroundTiles> writer(camera, profile);
  EXPECT_TRUE(WaitUntil([&] { return writer.MatchedReaders() == 1 && reader.MatchedWriters() == 1; }, 10s));
  for (int k = 0; k < count; ++k) {
    const asparagus_msgs::msg::GroundTile tile = Tile(static_cast<uint32_t>(k));
    {
      std::lock_guard<std::mutex> lock(mutex);
      written = std::chrono::steady_clock::now();
    }
    EXPECT_TRUE(writer.Write(tile));
    WaitUntil([&] { std::lock_guard<std::mutex> lock(mutex); return received == k; }, 1s, 1ms);
  }
  std::lock_guard<std::mutex> lock(mutex);
  return d;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// 10 % of the datagrams lost: every tile still arrives whole, repaired fragment by fragment.
TEST(TileLossTest, EveryTileArrivesWholeWhenATenthOfItsDatagramsIsLost) {
  LoadNetworkProfiles();
  Drops drops;
  const Delivery d = Send(topics::GroundTiles::kProfile, 0.10, 20, &drops);
  EXPECT_EQ(d.whole, 20);
  // The profile's datagrams (multi_host_udp.xml's maxMessageSize), ~136 per tile: at least one
  // dropped per tile.
  EXPECT_GT(drops.longest.load(), 8000u);
  EXPECT_LE(drops.longest.load(), 8900u);
  EXPECT_GT(drops.dropped.load(), 20);
  std::cout << "tiles whole " << d.whole << " of 20, datagrams dropped " << drops.dropped.load()
            << ", latency p50 " << Median(d.latency_ms) << " ms, max "
            << (d.latency_ms.empty() ? 0 : *std::max_element(d.latency_ms.begin(), d.latency_ms.end())) << " ms\n";
}

// Without loss each fragment goes about once: the reader answers a heartbeat only once the
// fragments in flight are in (heartbeatResponseDelay 4 ms: 150-190 datagrams per tile measured).
// Answering at once, it asked for them again: 200-450 per tile in 6 runs, 2.7 times its fragments at
// the median.
TEST(TileLossTest, WithoutLossAFragmentIsNotSentAgain) {
  LoadNetworkProfiles();
  Drops drops;
  const Delivery d = Send(topics::GroundTiles::kProfile, 0, 20, &drops);
  EXPECT_EQ(d.whole, 20);
  EXPECT_EQ(drops.dropped.load(), 0);
  const int fragments = 1200000 / 8800 + 1;  // of a tile, in the profile's datagrams (about: headers aside)
  const double per_tile = drops.sent.load() / 20.0;
  EXPECT_GT(per_tile, 0.9 * fragments);
  EXPECT_LT(per_tile, 2 * fragments);
  std::cout << "datagrams per tile " << per_tile << " for ~" << fragments << " fragments, latency p50 "
            << Median(d.latency_ms) << " ms\n";
}

// The guard: the same loss without repairs loses every tile (one survives only when each of its
// ~136 fragments reaches the reader).
TEST(TileLossTest, BestEffortTilesAreLostToTheSameLoss) {
  LoadNetworkProfiles();
  Drops drops;
  const Delivery d = Send("ground_tiles_best_effort", 0.10, 5, &drops);
  EXPECT_EQ(d.whole, 0);
  EXPECT_LE(drops.longest.load(), 8900u);
  EXPECT_GT(drops.dropped.load(), 5);
}

}  // namespace
}  // namespace asparagus
