// asparagus_bridge as a process over real DDS: what a Foxglove viewer gets (advertise, streams,
// status messages), a viewer that never reads, malformed samples, a topic without writer, a node that
// leaves, and the page's files and state.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <map>

#include "common/topic_catalogue.h"
#include "monitoring/decode.h"
#include "tests/monitoring/monitoring_support.h"

namespace asparagus::testing {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

uint32_t ChannelOf(const std::string& topic) {
  const auto& c = dds::TopicCatalogue();
  for (size_t i = 0; i < c.size(); ++i) {
    if (c[i].name == topic) return static_cast<uint32_t>(i + 1);
  }
  throw std::runtime_error("no topic " + topic);
}

std::string Subscribe(uint32_t subscription, const std::string& topic) {
  return json{{"op", "subscribe"}, {"subscriptions", {{{"id", subscription}, {"channelId", ChannelOf(topic)}}}}}.dump();
}

bool HasText(FoxgloveClient& c, const std::string& part) {
  for (const std::string& t : c.Texts()) {
    if (t.find(part) != std::string::npos) return true;
  }
  return false;
}

json State(uint16_t port) {
  const auto [status, body] = HttpGet(port, "/state.json");
  return status == 200 ? json::parse(body) : json();
}

json NodeOf(const json& state, const std::string& name) {
  if (state.is_null()) return json();
  for (const json& n : state["nodes"]) {
    if (n["name"] == name) return n;
  }
  return json();
}

json TopicOf(const json& state, const std::string& name) {
  if (state.is_null()) return json();
  for (const json& t : state["topics"]) {
    if (t["topic"] == name) return t;
  }
  return json();
}

class BridgeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    LoadSourceProfiles();
    domain_ = TestDomainId();
  }
  std::string Log(const std::string& name) const { return dir_.path() + "/" + name; }
  TempDir dir_;
  uint32_t domain_ = 0;
};

TEST_F(BridgeTest, AdvertisesEveryTopicWithItsOmgidlSchemaAndCdr) {
  Bridge bridge(domain_, Log("bridge.log"));
  ASSERT_NE(bridge.port(), 0) << "the bridge did not print its port";
  FoxgloveClient client(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return client.Texts().size() >= 2; }, seconds(5)));
  const json info = json::parse(client.Texts()[0]);
  EXPECT_EQ(info["op"], "serverInfo");
  const json advertise = json::parse(client.Texts()[1]);
  ASSERT_EQ(advertise["op"], "advertise");
  const auto& catalogue = dds::TopicCatalogue();
  ASSERT_EQ(advertise["channels"].size(), catalogue.size());
  for (size_t i = 0; i < catalogue.size(); ++i) {
    const json& c = advertise["channels"][i];
    EXPECT_EQ(c["topic"], catalogue[i].name);
    EXPECT_EQ(c["schemaName"], catalogue[i].idl_type);
    EXPECT_EQ(c["schema"], catalogue[i].idl_schema);
    EXPECT_EQ(c["encoding"], "cdr");
    EXPECT_EQ(c["schemaEncoding"], "omgidl");
  }
  EXPECT_EQ(advertise["channels"][1]["schemaName"], "sensor_msgs::msg::Image");
}

TEST_F(BridgeTest, StreamsTheSamplesOfASubscriptionAsTheirCdrBytes) {
  Bridge bridge(domain_, Log("bridge.log"));
  FoxgloveClient client(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return client.Texts().size() >= 2; }, seconds(5)));
  client.SendText(Subscribe(7, "rt/diagnostics"));
  FakeNode node(domain_, "camera_node/cam0");
  std::vector<std::string> frames;
  const TimeNs before = WallClockNow();
  // Reports until one of this node's is through (the bridge's own reports come too).
  ASSERT_TRUE(WaitUntil(
      [&] {
        node.Report(dds::Health::kWarn, "late frames", dds::DiagnosticValues().Add("frames_late", int64_t{12}));
        for (const std::string& f : client.Binaries()) {
          if (f.find("camera_node/cam0") != std::string::npos) frames.push_back(f);
        }
        return !frames.empty();
      },
      seconds(10), milliseconds(100)));
  const std::string& f = frames[0];
  ASSERT_GT(f.size(), 13u);
  EXPECT_EQ(static_cast<uint8_t>(f[0]), 0x01);
  EXPECT_EQ(static_cast<uint8_t>(f[1]), 7);  // subscription id, little-endian
  uint64_t t = 0;
  for (int i = 7; i >= 0; --i) t = (t << 8) | static_cast<uint8_t>(f[5 + i]);
  EXPECT_GE(static_cast<TimeNs>(t), before);
  EXPECT_LE(static_cast<TimeNs>(t), WallClockNow());
  std::string error;
  const auto m = monitoring::Decode<topics::Diagnostics::PubSubType>(std::vector<uint8_t>(f.begin() + 13, f.end()), &error);
  ASSERT_TRUE(m) << error;
  ASSERT_EQ(m->status().size(), 1u);
  EXPECT_EQ(m->status()[0].name(), "camera_node/cam0");
  EXPECT_EQ(m->status()[0].level(), 1);
  EXPECT_EQ(m->status()[0].message(), "late frames");
  EXPECT_EQ(m->status()[0].values()[0].key(), "frames_late");
  EXPECT_EQ(m->status()[0].values()[0].value(), "12");
}

// A viewer that never reads keeps at most its send limit; another viewer of the same topic gets
// every image meanwhile, and the page's reader goes on.
TEST_F(BridgeTest, AViewerThatNeverReadsBlocksNoOneAndStaysWithinItsLimit) {
  Bridge bridge(domain_, Log("bridge.log"), {"--client-queue-mb", "4"});
  ScenePublisher scene(domain_);
  ASSERT_TRUE(WaitUntil([&] { return scene.MatchedReaders() >= 1; }, seconds(10)));
  StalledClient stalled(bridge.port(), Subscribe(1, "rt/asparagus/ground_image"));
  FoxgloveClient fast(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return fast.Texts().size() >= 2; }, seconds(5)));
  fast.SendText(Subscribe(1, "rt/asparagus/ground_image"));
  // The subscription is in once an image comes through.
  ASSERT_TRUE(WaitUntil([&] { scene.PublishInstant(0); return fast.BinaryCount() > 0; }, seconds(10), milliseconds(50)));
  const double rss_before = ResidentMb(bridge.process().pid());
  const size_t received_before = fast.BinaryCount();
  constexpr int kImages = 200;  // 800 KB each: 160 MB in 4 s
  for (int k = 1; k <= kImages; ++k) {
    scene.PublishInstant(k);
    std::this_thread::sleep_for(milliseconds(20));  // 50 Hz, the publishing rate
  }
  EXPECT_TRUE(WaitUntil([&] { return fast.BinaryCount() - received_before >= kImages * 9 / 10; }, seconds(10)))
      << fast.BinaryCount() - received_before << " of " << kImages;
  const double rss_growth = ResidentMb(bridge.process().pid()) - rss_before;
  RecordProperty("rss_growth_mb", std::to_string(rss_growth));
  EXPECT_LT(rss_growth, 40) << "the stalled client's queue grew past its limit";
  const json state = State(bridge.port());
  EXPECT_GE(state["image"]["id"].get<int>(), kImages * 9 / 10) << "the page's reader was held up";
  ASSERT_TRUE(WaitUntil(
      [&] {
        const json n = NodeOf(State(bridge.port()), "asparagus_bridge");
        return !n.is_null() && n["drops"].contains("messages_dropped") && n["drops"]["messages_dropped"] != "0";
      },
      seconds(5), milliseconds(100)));
}

TEST_F(BridgeTest, AMalformedSampleIsReportedAndNotForwarded) {
  Bridge bridge(domain_, Log("bridge.log"));
  FoxgloveClient client(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return client.Texts().size() >= 2; }, seconds(5)));
  client.SendText(Subscribe(3, "rt/asparagus/tracks"));
  dds::Participant participant(domain_, "bad_writer");
  const dds::CatalogueTopic* tracks = dds::FindCatalogueTopic("rt/asparagus/tracks");
  dds::RawWriter writer(participant, tracks->name, tracks->dds_type, dds::WriterProfileQos(participant, tracks->qos_profile));
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() >= 1; }, seconds(10)));
  // A header (stamp, empty frame id) and then nothing: the pose is cut short.
  const std::vector<uint8_t> bad = {0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  ASSERT_TRUE(WaitUntil(
      [&] {
        writer.Write(bad.data(), bad.size());
        return HasText(client, "rt/asparagus/tracks: a sample does not decode as asparagus_msgs::msg::TrackArray");
      },
      seconds(10), milliseconds(100)));
  EXPECT_EQ(client.BinaryCount(), 0u);
  const json topic = TopicOf(State(bridge.port()), "rt/asparagus/tracks");
  EXPECT_EQ(topic["state"].get<std::string>().rfind("malformed: ", 0), 0u) << topic.dump();
  EXPECT_TRUE(bridge.process().Running());
}

TEST_F(BridgeTest, ATopicWithoutWriterIsSaid) {
  Bridge bridge(domain_, Log("bridge.log"));
  FoxgloveClient client(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return client.Texts().size() >= 2; }, seconds(5)));
  client.SendText(Subscribe(4, "rt/asparagus/calibration"));
  EXPECT_TRUE(WaitUntil([&] { return HasText(client, "rt/asparagus/calibration: no writer"); }, seconds(5)));
  EXPECT_EQ(TopicOf(State(bridge.port()), "rt/asparagus/calibration")["state"], "no writer");
  client.SendText(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":99},{"id":4,"channelId":1}]})");
  EXPECT_TRUE(WaitUntil([&] { return HasText(client, "subscription 5: no channel 99"); }, seconds(5)));
  EXPECT_TRUE(WaitUntil([&] { return HasText(client, "subscription id 4 is already in use"); }, seconds(5)));
  client.SendText("{not json");
  EXPECT_TRUE(WaitUntil([&] { return HasText(client, "request ignored: not JSON"); }, seconds(5)));
}

// The page shows it GONE; a viewer of a topic it was the only writer of is told the topic has none.
TEST_F(BridgeTest, ANodeThatLeavesShowsAsGone) {
  Bridge bridge(domain_, Log("bridge.log"));
  FoxgloveClient client(bridge.port());
  ASSERT_TRUE(WaitUntil([&] { return client.Texts().size() >= 2; }, seconds(5)));
  client.SendText(Subscribe(2, "rt/asparagus/progress"));
  auto node = std::make_unique<FakeNode>(domain_, "fusion_node");
  ASSERT_TRUE(WaitUntil(
      [&] {
        node->Report(dds::Health::kOk, "fusing", {});
        node->Progress(WallClockNow());
        return NodeOf(State(bridge.port()), "fusion_node")["state"] == "OK" && client.BinaryCount() > 0;
      },
      seconds(10), milliseconds(100)));
  const size_t statuses = client.Texts().size();
  node.reset();
  EXPECT_TRUE(WaitUntil([&] { return NodeOf(State(bridge.port()), "fusion_node")["state"] == "GONE"; }, seconds(3)));
  EXPECT_TRUE(WaitUntil(
      [&] {
        const auto texts = client.Texts();
        for (size_t i = statuses; i < texts.size(); ++i) {
          if (texts[i].find("rt/asparagus/progress: no writer") != std::string::npos) return true;
        }
        return false;
      },
      seconds(3)));
}

TEST_F(BridgeTest, ServesThePageAndRefusesOtherSubprotocolsAndPaths) {
  Bridge bridge(domain_, Log("bridge.log"));
  const auto [status, body] = HttpGet(bridge.port(), "/");
  EXPECT_EQ(status, 200);
  EXPECT_NE(body.find("<script src=\"page.js\">"), std::string::npos);
  EXPECT_EQ(HttpGet(bridge.port(), "/page.js").first, 200);
  EXPECT_EQ(HttpGet(bridge.port(), "/../etc/passwd").first, 404);
  EXPECT_EQ(HttpGet(bridge.port(), "/ground_image.png").first, 404);  // none yet
  const json state = State(bridge.port());
  EXPECT_TRUE(state["image"].is_null());
  EXPECT_EQ(TopicOf(state, "rt/asparagus/ground_image")["state"], "no writer");
}

// Foxglove's own client (tests/monitoring/page_check/check_foxglove.mjs) decodes the streams with
// the advertised schemas.
TEST_F(BridgeTest, FoxglovesOwnClientDecodesTheStreamsWithTheAdvertisedSchemas) {
  const std::string check = ASPARAGUS_SOURCE_DIR "/tests/monitoring/page_check";
  ASSERT_TRUE(std::filesystem::exists(check + "/node_modules/@foxglove/ws-protocol")) << "run scripts/setup.sh";
  Bridge bridge(domain_, Log("bridge.log"));
  ScenePublisher scene(domain_);
  FakeNode node(domain_, "tracker_node");
  Repeat publish(milliseconds(50), [&](int k) {
    scene.PublishInstant(k);
    node.Report(dds::Health::kOk, "tracking", dds::DiagnosticValues().Add("steps", int64_t{k}));
  });
  ChildProcess client({"/usr/bin/env", "node", check + "/check_foxglove.mjs", "ws://127.0.0.1:" + std::to_string(bridge.port()),
                       "rt/asparagus/ground_image", "rt/asparagus/tracks", "rt/diagnostics"},
                      Log("foxglove.log"));
  int status = -1;
  ASSERT_TRUE(WaitUntil([&] { return !client.Running(&status); }, seconds(30)));
  std::ifstream log(Log("foxglove.log"));
  std::map<std::string, json> first;
  for (std::string line; std::getline(log, line);) {
    if (!line.empty() && line[0] == '{') first[json::parse(line)["topic"]] = json::parse(line);
    else ADD_FAILURE() << line;
  }
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const json& image = first["rt/asparagus/ground_image"];
  EXPECT_EQ(image["schemaName"], "sensor_msgs::msg::Image");
  EXPECT_EQ(image["message"]["width"], 1000);
  EXPECT_EQ(image["message"]["height"], 800);
  EXPECT_EQ(image["message"]["encoding"], "mono8");
  EXPECT_EQ(image["message"]["header"]["frame_id"], "rig");
  EXPECT_EQ(image["message"]["data"]["length"], 800000);
  const json head = image["message"]["data"]["head"];
  EXPECT_EQ((head[1].get<int>() - head[0].get<int>() + 256) % 256, 1);  // pixel (u, 0) = (u + k) % 256
  const json& tracks = first["rt/asparagus/tracks"]["message"]["tracks"];
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0]["id"], 100);
  EXPECT_EQ(tracks[1]["id"], 101);
  EXPECT_DOUBLE_EQ(tracks[0]["stem_length_m"], 0.22);
  const json& status0 = first["rt/diagnostics"]["message"]["status"][0];
  EXPECT_TRUE(status0["name"] == "tracker_node" || status0["name"] == "asparagus_bridge") << status0;
}

TEST(BridgeCommandLine, HelpAndBadOptions) {
  const std::string bin = ASPARAGUS_BINARY_DIR "/bin/asparagus_bridge";
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " --help > /dev/null").c_str())), 0);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " --port 70000 --profiles x 2> /dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " --bogus 1 2> /dev/null").c_str())), 2);
}

}  // namespace
}  // namespace asparagus::testing
