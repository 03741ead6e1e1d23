// recorder and replay as processes over real DDS (recording/README.md). One recording of every
// topic, every field filled, published by real participants (SetUpTestSuite), is checked three
// ways: our reader (channels, schemas, QoS against deploy/dds/qos.xml, bytes against the typed
// serializer), the MCAP ecosystem's readers (tests/recording/mcap_check: CRCs, every message
// decoded with the file's schema, field values against what was published), and a replay into
// typed readers. Then: the replay's timing, bad files and options, a recorder killed mid-run, a
// recorder on a full disk.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "camera_node/capture/frame_recording.h"
#include "common/dds.h"
#include "common/raw_dds.h"
#include "common/topics.h"
#include "recording/channel_info.h"
#include "recording/file_io.h"
#include "recording/mcap.h"
#include "tests/recording/sample_messages.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using recording::FileSource;
using testing::Expectations;
using testing::Fields;
using testing::LoadSourceProfiles;
using testing::TempDir;
using testing::WaitUntil;
namespace mcap = recording::mcap;

const std::string kProfiles = ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml," ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml";
const std::string kCheck = ASPARAGUS_SOURCE_DIR "/tests/recording/mcap_check/check_mcap.mjs";
constexpr int kSamples = 3;  // per topic
constexpr size_t kTopics = 11;  // all of common/topics.h

struct Finished {
  int exit_code = -1;  // -1: killed or did not end in time
  std::string output;  // stdout and stderr
};

using asparagus::testing::FileText;

Finished WaitFor(testing::ChildProcess& child, const std::string& log, std::chrono::milliseconds timeout) {
  Finished f;
  int status = 0;
  if (WaitUntil([&] { return !child.Running(&status); }, timeout) && WIFEXITED(status)) f.exit_code = WEXITSTATUS(status);
  f.output = FileText(log);
  return f;
}

Finished RunToEnd(const std::vector<std::string>& argv, std::chrono::milliseconds timeout = 60s) {
  TempDir dir;
  const std::string log = dir.path() + "/output.txt";
  testing::ChildProcess child(argv, log);
  return WaitFor(child, log, timeout);
}

// tests/recording/mcap_check/check_mcap.mjs on `file`, with Debian's node.
Finished EcosystemCheck(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/env", "node", kCheck};
  argv.insert(argv.end(), args.begin(), args.end());
  Finished f = RunToEnd(argv);
  if (f.output.find("Cannot find package") != std::string::npos) {
    f.output += "\n(the npm packages are missing: run scripts/setup.sh, which runs npm ci in tests/recording/mcap_check)";
  }
  return f;
}

std::vector<std::string> RecorderArgs(uint32_t domain, const std::string& out, const std::vector<std::string>& more = {}) {
  std::vector<std::string> a = {RECORDER_BINARY, "--out", out, "--domain", std::to_string(domain), "--profiles", kProfiles};
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

uint64_t FileSize(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
}

// Typed writers of every topic, each with its samples 0..kSamples-1.
class SystemPublishers {
 public:
  SystemPublishers(uint32_t domain, Expectations* expect)
      : participant_(domain, "system"),
        tiles_(participant_),
        image_(participant_),
        hypotheses_(participant_),
        tracks_(participant_),
        targets_(participant_),
        calibration_(participant_),
        features_(participant_),
        odometry_(participant_),
        progress_(participant_),
        triggers_(participant_),
        diagnostics_(participant_) {
    Fill(tiles_, testing::MakeTile, expect);
    Fill(image_, testing::MakeGroundImage, expect);
    Fill(hypotheses_, testing::MakeHypotheses, expect);
    Fill(tracks_, testing::MakeTracks, expect);
    Fill(targets_, testing::MakeTarget, expect);
    Fill(calibration_, testing::MakeCalibration, expect);
    Fill(features_, testing::MakeCalibFeatures, expect);
    Fill(odometry_, testing::MakeOdometry, expect);
    Fill(progress_, testing::MakeProgress, expect);
    Fill(triggers_, testing::MakeTrigger, expect);
    Fill(diagnostics_, testing::MakeDiagnostics, expect);
  }
  // Calls f(stream) for each topic's stream (its Topic, writer and samples).
  template <class F>
  void ForEach(F f) {
    f(tiles_), f(image_), f(hypotheses_), f(tracks_), f(targets_), f(calibration_), f(features_), f(odometry_),
        f(progress_), f(triggers_), f(diagnostics_);
  }
  // Each writer has its readers: the recorder's, and on rt/diagnostics also the test's own
  // (RecorderFigures), which alone would acknowledge the reliable samples.
  bool AllMatched() {
    bool all = true;
    ForEach([&](auto& s) {
      const bool diagnostics = std::string(std::remove_reference_t<decltype(s)>::Topic::kName) == topics::Diagnostics::kName;
      all = all && s.writer.MatchedReaders() >= (diagnostics ? 2 : 1);
    });
    return all;
  }
  // Every sample; `best_effort_only` sends those of best-effort topics again.
  void Publish(bool best_effort_only) {
    ForEach([&](auto& s) {
      if (best_effort_only && s.writer.get()->get_qos().reliability().kind == eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS) {
        return;
      }
      for (const auto& m : s.samples) EXPECT_TRUE(s.writer.Write(m));
    });
  }
  void WaitForAcknowledgments() {
    ForEach([&](auto& s) { s.writer.get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)); });
  }
  // The serialized bytes of sample k of each topic.
  std::map<std::string, std::vector<std::vector<uint8_t>>> Bytes() {
    std::map<std::string, std::vector<std::vector<uint8_t>>> out;
    ForEach([&](auto& s) {
      using TopicT = typename std::remove_reference_t<decltype(s)>::Topic;
      for (const auto& m : s.samples) out[TopicT::kName].push_back(testing::Serialize<TopicT>(m));
    });
    return out;
  }
  dds::Participant& participant() { return participant_; }

 private:
  template <class TopicT>
  struct Stream {
    using Topic = TopicT;  // the descriptor of common/topics.h
    explicit Stream(dds::Participant& p) : writer(p) {}
    dds::Writer<TopicT> writer;
    std::vector<typename TopicT::PubSubType::type> samples;
  };
  template <class TopicT, class Make>
  void Fill(Stream<TopicT>& s, Make make, Expectations* expect) {
    const bool diagnostics = std::string(TopicT::kName) == topics::Diagnostics::kName;
    // The recorder's own diagnostics are recorded too: they have other names.
    expect->Topic(TopicT::kName, diagnostics ? "status.0.name" : "header.stamp.sec", kSamples, diagnostics ? 1000 : kSamples * 50,
                  diagnostics);
    for (int k = 0; k < kSamples; ++k) s.samples.push_back(make(k, expect->Add(TopicT::kName)));
  }

  dds::Participant participant_;
  Stream<topics::GroundTiles> tiles_;
  Stream<topics::GroundImage> image_;
  Stream<topics::Hypotheses> hypotheses_;
  Stream<topics::Tracks> tracks_;
  Stream<topics::HarvestTargets> targets_;
  Stream<topics::Calibration> calibration_;
  Stream<topics::CalibFeatures> features_;
  Stream<topics::Odometry> odometry_;
  Stream<topics::Progress> progress_;
  Stream<topics::Triggers> triggers_;
  Stream<topics::Diagnostics> diagnostics_;
};

// The recorder's figures from its rt/diagnostics reports.
class RecorderFigures {
 public:
  explicit RecorderFigures(dds::Participant& p)
      : reader_(p, [this](const diagnostic_msgs::msg::DiagnosticArray& a, const auto&) {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const auto& s : a.status()) {
            if (s.name() != "recorder") continue;
            for (const auto& kv : s.values()) figures_[kv.key()] = kv.value();
          }
        }) {}
  double Get(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = figures_.find(key);
    return it == figures_.end() ? -1 : std::stod(it->second);
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::string> figures_;
  dds::Reader<topics::Diagnostics> reader_;
};

class RecordingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    LoadSourceProfiles();
    dir_ = new TempDir;
    file_ = dir_->path() + "/system.mcap";
    const uint32_t domain = testing::TestDomainId();
    Expectations expect;
    const std::string log = dir_->path() + "/recorder.txt";
    testing::ChildProcess recorder(RecorderArgs(domain, file_), log);
    {
      SystemPublishers system(domain, &expect);
      RecorderFigures figures(system.participant());
      ASSERT_TRUE(WaitUntil([&] { return system.AllMatched(); }, 20s)) << FileText(log);
      system.Publish(false);
      system.WaitForAcknowledgments();
      // Best-effort samples may be lost: sent again until the recorder has written them all.
      auto all_written = [&] {
        bool all = true;
        system.ForEach([&](auto& s) {
          const std::string name = std::remove_reference_t<decltype(s)>::Topic::kName;
          all = all && figures.Get(name.substr(name.rfind('/') + 1) + "_written") >= kSamples;
        });
        return all;
      };
      for (int attempt = 0; attempt < 20 && !WaitUntil(all_written, 1500ms); ++attempt) system.Publish(true);
      ASSERT_TRUE(all_written()) << FileText(log);
      bytes_ = new std::map<std::string, std::vector<std::vector<uint8_t>>>(system.Bytes());
    }
    ASSERT_EQ(recorder.Stop(), 0) << FileText(log);
    recorder_output_ = new std::string(FileText(log));
    expectations_ = dir_->path() + "/expect.json";
    std::ofstream(expectations_) << expect.Json();
  }
  static void TearDownTestSuite() {
    delete bytes_;
    delete recorder_output_;
    delete dir_;
  }

  static TempDir* dir_;
  static std::string file_, expectations_;
  static std::string* recorder_output_;
  static std::map<std::string, std::vector<std::vector<uint8_t>>>* bytes_;
};
TempDir* RecordingTest::dir_ = nullptr;
std::string RecordingTest::file_, RecordingTest::expectations_;
std::string* RecordingTest::recorder_output_ = nullptr;
std::map<std::string, std::vector<std::vector<uint8_t>>>* RecordingTest::bytes_ = nullptr;

// deploy/dds/qos.xml's writer profiles.
TEST_F(RecordingTest, EveryTopicIsAChannelWithItsSchemaAndQos) {
  FileSource source(file_);
  const mcap::Summary s = mcap::ReadSummary(source);
  std::map<std::string, mcap::Channel> by_topic;
  for (const auto& [id, c] : s.channels) by_topic[c.topic] = c;
  ASSERT_EQ(by_topic.size(), kTopics) << *recorder_output_;
  const std::map<std::string, std::string> tiles = {{"dds_type", "asparagus_msgs::msg::dds_::GroundTile_"},
                                                    {"reliability", "best_effort"}, {"durability", "volatile"},
                                                    {"history", "keep_last"}, {"history_depth", "2"},
                                                    {"qos_profile", "ground_tiles"}};
  EXPECT_EQ(by_topic.at("rt/asparagus/ground_tiles").metadata, tiles);
  const recording::ChannelInfo targets = recording::FromChannel(by_topic.at("rt/asparagus/harvest_targets"));
  EXPECT_EQ(targets.qos.reliability, EndpointQos::Reliability::kReliable);
  EXPECT_EQ(targets.qos.durability, EndpointQos::Durability::kTransientLocal);
  EXPECT_EQ(targets.qos.depth, 256);
  EXPECT_EQ(recording::FromChannel(by_topic.at("rt/asparagus/calib_features")).qos.depth, 16);
  EXPECT_EQ(recording::FromChannel(by_topic.at("rt/diagnostics")).qos.depth, 32);
  EXPECT_EQ(recording::FromChannel(by_topic.at("rt/asparagus/progress")).qos.depth, 1);
  EXPECT_EQ(recording::FromChannel(by_topic.at("rt/asparagus/triggers")).qos.depth, 8);
  EXPECT_EQ(recording::FromChannel(by_topic.at("rt/asparagus/odometry")).dds_type,
            "geometry_msgs::msg::dds_::TwistWithCovarianceStamped_");
  const mcap::Schema& tile_schema = s.schemas.at(by_topic.at("rt/asparagus/ground_tiles").schema_id);
  EXPECT_EQ(tile_schema.name, "asparagus_msgs::msg::GroundTile");
  EXPECT_EQ(tile_schema.encoding, "omgidl");
  EXPECT_NE(tile_schema.data.find("struct PixelSpan {"), std::string::npos);
  EXPECT_NE(tile_schema.data.find("module builtin_interfaces {"), std::string::npos);  // includes inlined
  EXPECT_EQ(tile_schema.data.find('#'), std::string::npos);
  EXPECT_EQ(by_topic.at("rt/asparagus/tracks").message_encoding, "cdr");
  ASSERT_TRUE(s.statistics.has_value());
  EXPECT_GE(s.statistics->message_count, kTopics * kSamples);
}

// The recorded bytes are the typed serializer's for the sample published, as the RTPS DATA
// submessage carries them (recorder's own diagnostics aside).
TEST_F(RecordingTest, MessagesAreTheBytesOnTheWire) {
  FileSource source(file_);
  const mcap::Summary s = mcap::ReadSummary(source);
  std::map<std::string, std::set<int>> seen;
  mcap::ReadMessages(source, s, {}, [&](const mcap::Message& m) {
    const std::string& topic = s.channels.at(m.channel_id).topic;
    // Every type of the system starts with its std_msgs/Header: the stamp tells the sample (1000 + k).
    std_msgs::msg::Header header;
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(const_cast<uint8_t*>(m.data)), m.size);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    header.deserialize(cdr);
    const int k = header.stamp().sec() - 1000;
    if (topic == topics::Diagnostics::kName && (k < 0 || k >= kSamples)) return true;  // the recorder's own
    EXPECT_GE(k, 0) << topic;
    EXPECT_LT(k, kSamples) << topic;
    if (k < 0 || k >= kSamples) return true;
    // The serializer's bytes, which the DATA submessage may pad with up to 3 zeros (to a multiple
    // of 4 bytes) or not.
    const std::vector<uint8_t>& serialized = bytes_->at(topic)[k];
    const std::vector<uint8_t> got(m.data, m.data + m.size);
    bool same = got.size() >= serialized.size() && got.size() < serialized.size() + 4 &&
                std::equal(serialized.begin(), serialized.end(), got.begin());
    for (size_t i = serialized.size(); same && i < got.size(); ++i) same = got[i] == 0;
    EXPECT_TRUE(same) << topic << " sample " << k << ": " << got.size() << " bytes recorded, " << serialized.size()
                      << " serialized";
    EXPECT_LE(m.publish_time_ns, m.log_time_ns) << topic;
    seen[topic].insert(k);
    return true;
  });
  EXPECT_EQ(seen.size(), kTopics);
  for (const auto& [topic, ks] : seen) EXPECT_EQ(ks.size(), static_cast<size_t>(kSamples)) << topic;
}

TEST_F(RecordingTest, TheEcosystemsReadersDecodeEveryField) {
  const Finished f = EcosystemCheck({file_, "--expect", expectations_});
  EXPECT_EQ(f.exit_code, 0) << f.output;
  EXPECT_NE(f.output.find("rt/asparagus/ground_tiles: "), std::string::npos) << f.output;
}

// camera_node's frame recordings (camera_node/capture/frame_recording.h) are read by the same
// readers: CRCs, the CameraFrame schema in the file, every field of each frame.
TEST(FrameRecordingFileTest, TheEcosystemsReadersDecodeEveryFieldOfEachFrame) {
  TempDir dir;
  const std::string path = dir.path() + "/cam3.mcap";
  std::string messages;
  {
    camera::FrameRecorder recorder("cam3", {}, path);
    const config::PixelFormat formats[] = {config::BAYER_RG8, config::MONO8, config::RGB8};
    for (int i = 0; i < 3; ++i) {
      Frame f;
      f.camera_id = "cam3";
      f.trigger_stamp_ns = 1'700'000'001'000'000'000 + i * 18'181'818;
      f.frame_index = 7 + static_cast<uint64_t>(i);
      f.pixel_format = formats[i];
      f.raw = cv::Mat(6, 8, formats[i] == config::RGB8 ? CV_8UC3 : CV_8UC1, cv::Scalar(i + 1, 2, 3));
      ASSERT_TRUE(recorder.Record(f));
      const char* encoding[] = {"bayer_rggb8", "mono8", "rgb8"};
      messages += std::string(i ? "," : "") + "{\"frame_index\": \"" + std::to_string(7 + i) + "\", \"camera_id\": \"cam3\"," +
                  " \"header.frame_id\": \"cam3\", \"header.stamp.sec\": 1700000001, \"header.stamp.nanosec\": " +
                  std::to_string(i * 18'181'818) + ", \"width\": 8, \"height\": 6, \"encoding\": \"" + encoding[i] +
                  "\", \"step\": " + std::to_string(i == 2 ? 24 : 8) + ", \"data.length\": " + std::to_string(i == 2 ? 144 : 48) +
                  ", \"data.0\": " + std::to_string(i + 1) + "}";
    }
    recorder.Stop();
    ASSERT_FALSE(recorder.Stats().error);
  }
  const std::string expect = dir.Write("expect.json", "{\"topics\": {\"camera_frames/cam3\": {\"min_count\": 3, \"max_count\": 3,"
                                                      " \"key\": \"frame_index\", \"messages\": [" + messages + "]}}}");
  const Finished f = EcosystemCheck({path, "--expect", expect});
  EXPECT_EQ(f.exit_code, 0) << f.output;
  EXPECT_NE(f.output.find("camera_frames/cam3: 3 messages decoded"), std::string::npos) << f.output;
}

// Every sample comes out of replay into typed readers unchanged, from writers of the recorded QoS.
TEST_F(RecordingTest, ReplayPublishesTheRecordingWithItsQos) {
  const uint32_t domain = testing::TestDomainId();
  std::mutex mutex;
  std::map<std::string, EndpointQos> offered;  // the replay's writers, as discovery sees them
  dds::WriterDiscovery discovery([&](const dds::DiscoveredWriter& w) {
    std::lock_guard<std::mutex> lock(mutex);
    offered[w.topic] = w.qos;
  });
  dds::Participant participant(domain, "replay_reader", &discovery);
  std::map<std::string, std::set<int>> received;
  auto keep = [&](const std::string& topic, const std_msgs::msg::Header& h, bool same) {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_TRUE(same) << topic << " sample " << h.stamp().sec() - 1000;
    received[topic].insert(h.stamp().sec() - 1000);
  };
  std::vector<std::shared_ptr<void>> readers;
  auto read = [&](auto topic_tag, auto make) {
    using TopicT = decltype(topic_tag);
    using Sample = typename TopicT::PubSubType::type;
    readers.push_back(std::make_shared<dds::Reader<TopicT>>(participant, [&, make](const Sample& m, const auto&) {
      const int k = m.header().stamp().sec() - 1000;
      if (k < 0 || k >= kSamples) return;  // the recorder's own diagnostics
      Fields f;
      keep(TopicT::kName, m.header(), m == make(k, f));
    }));
  };
  read(topics::GroundTiles{}, testing::MakeTile);
  read(topics::GroundImage{}, testing::MakeGroundImage);
  read(topics::Hypotheses{}, testing::MakeHypotheses);
  read(topics::Tracks{}, testing::MakeTracks);
  read(topics::HarvestTargets{}, testing::MakeTarget);
  read(topics::Calibration{}, testing::MakeCalibration);
  read(topics::CalibFeatures{}, testing::MakeCalibFeatures);
  read(topics::Odometry{}, testing::MakeOdometry);
  read(topics::Progress{}, testing::MakeProgress);
  read(topics::Triggers{}, testing::MakeTrigger);
  read(topics::Diagnostics{}, testing::MakeDiagnostics);
  // Looped: best-effort samples sent before a reader has matched the replay's writer are lost.
  TempDir dir;
  const std::string log = dir.path() + "/replay.txt";
  testing::ChildProcess replay({REPLAY_BINARY, file_, "--domain", std::to_string(domain), "--profiles", kProfiles,
                                "--wait-for-readers", "20", "--rate", "5", "--loop"},
                               log);
  EXPECT_TRUE(WaitUntil([&] {
    std::lock_guard<std::mutex> lock(mutex);
    size_t complete = 0;
    for (const auto& [topic, ks] : received) complete += ks.size() == kSamples;
    return complete == kTopics;
  }, 30s)) << FileText(log);
  const int status = replay.Stop();
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << FileText(log);
  const Finished f{0, FileText(log)};
  // The recording's QoS (qos.xml's profiles) on the replay's writers.
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(offered.size(), kTopics);
  EXPECT_EQ(offered.at("rt/asparagus/harvest_targets").reliability, EndpointQos::Reliability::kReliable);
  EXPECT_EQ(offered.at("rt/asparagus/harvest_targets").durability, EndpointQos::Durability::kTransientLocal);
  EXPECT_EQ(offered.at("rt/diagnostics").durability, EndpointQos::Durability::kVolatile);
  EXPECT_EQ(offered.at("rt/asparagus/ground_tiles").reliability, EndpointQos::Reliability::kBestEffort);
  EXPECT_NE(f.output.find("on " + std::to_string(kTopics) + " topics"), std::string::npos) << f.output;
  EXPECT_EQ(offered.at("rt/asparagus/triggers").durability, EndpointQos::Durability::kTransientLocal);
}

// The files replay refuses: exit code 2, the offset and the reason.
TEST_F(RecordingTest, BadFilesAreErrorsNamingTheOffsetAndReason) {
  const std::vector<uint8_t> good = [&] {
    std::ifstream in(file_, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
  }();
  FileSource source(file_);
  const mcap::Summary summary = mcap::ReadSummary(source);
  TempDir dir;
  auto write = [&](const std::string& name, const std::vector<uint8_t>& bytes) {
    std::ofstream(dir.path() + "/" + name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return dir.path() + "/" + name;
  };
  auto replay = [&](const std::string& path, const std::vector<std::string>& more = {}) {
    std::vector<std::string> argv = {REPLAY_BINARY, path, "--domain", std::to_string(testing::TestDomainId()),
                                     "--profiles", kProfiles, "--rate", "50"};
    argv.insert(argv.end(), more.begin(), more.end());
    return RunToEnd(argv);
  };
  const std::string text = "name,value\n";
  Finished f = replay(write("foreign.mcap", std::vector<uint8_t>(text.begin(), text.end())));
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("foreign.mcap: offset 0: not an MCAP file: it starts with 6e 61 6d 65 2c 76 61 6c"),
            std::string::npos) << f.output;

  const size_t half = good.size() / 2;
  const std::string cut = write("cut.mcap", std::vector<uint8_t>(good.begin(), good.begin() + half));
  f = replay(cut);
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("offset " + std::to_string(half - 8) + ": no closing MCAP magic: the file is truncated"),
            std::string::npos) << f.output;
  // --recover plays its complete chunks.
  f = replay(cut, {"--recover"});
  EXPECT_EQ(f.exit_code, 0) << f.output;
  EXPECT_NE(f.output.find("complete chunks before it"), std::string::npos) << f.output;

  std::vector<uint8_t> corrupt = good;
  const mcap::ChunkIndex& chunk = summary.chunks.at(summary.chunks.size() / 2);
  corrupt[chunk.chunk_start_offset + chunk.chunk_length - 100] ^= 0x10;
  f = replay(write("corrupt.mcap", corrupt));
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("during the replay: offset " + std::to_string(chunk.chunk_start_offset) + ": "),
            std::string::npos) << f.output;
  EXPECT_TRUE(f.output.find("CRC mismatch") != std::string::npos ||
              f.output.find("does not decompress") != std::string::npos) << f.output;

  f = replay(dir.path() + "/missing.mcap");
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("missing.mcap: cannot open: No such file or directory"), std::string::npos) << f.output;
}

// A recorded calibration that every node refuses (a camera with no focal length) stops a lockstep
// replay before anything is published: its schedule would wait for a version no node holds.
TEST(ReplayLockstepTest, AMalformedCalibrationIsAnErrorNamingItsLogTime) {
  TempDir dir;
  const std::string path = dir.path() + "/calibration.mcap";
  const uint64_t t = 1'700'000'000'000'000'000ull;
  {
    recording::FileSink sink(path);
    mcap::Writer w(sink);
    recording::ChannelInfo info;
    info.dds_type = topics::Calibration::PubSubType().getName();
    info.qos.reliability = EndpointQos::Reliability::kReliable;
    info.qos.durability = EndpointQos::Durability::kTransientLocal;
    const uint16_t channel = w.AddChannel(0, topics::Calibration::kName, "cdr", recording::ToMetadata(info));
    Fields f;
    asparagus_msgs::msg::RigCalibration calibration = testing::MakeCalibration(1, f);
    calibration.cameras()[0].fx_px(0);
    const std::vector<uint8_t> bytes = testing::Serialize<topics::Calibration>(calibration);
    w.Write(mcap::Message{channel, 0, t, t, bytes.data(), bytes.size()});
    w.Close();
  }
  const Finished f = RunToEnd({REPLAY_BINARY, path, "--domain", std::to_string(testing::TestDomainId()), "--profiles",
                               kProfiles, "--pace", "lockstep"});
  EXPECT_EQ(f.exit_code, 2) << f.output;
  EXPECT_NE(f.output.find("rt/asparagus/calibration: the message of log time " + std::to_string(t) +
                          ": calibration of camera 'cam0' has a bad focal length or size"),
            std::string::npos)
      << f.output;
}

TEST(RecordingCommandsTest, HelpAndBadOptions) {
  for (const char* binary : {RECORDER_BINARY, REPLAY_BINARY}) {
    Finished f = RunToEnd({binary, "--help"});
    EXPECT_EQ(f.exit_code, 0);
    EXPECT_EQ(f.output.rfind("usage: ", 0), 0u) << f.output;
    f = RunToEnd({binary, "--bogus", "1"});
    EXPECT_EQ(f.exit_code, 2);
    EXPECT_NE(f.output.find("unknown option --bogus"), std::string::npos) << f.output;
  }
  Finished f = RunToEnd({RECORDER_BINARY, "--out", "x.mcap", "--profiles", kProfiles, "--compression", "gzip"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("--compression must be zstd, lz4 or none"), std::string::npos) << f.output;
  f = RunToEnd({REPLAY_BINARY, "x.mcap", "--profiles", kProfiles, "--rate", "fast"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("--rate needs a number, got 'fast'"), std::string::npos) << f.output;
  f = RunToEnd({REPLAY_BINARY, "x.mcap", "--profiles", kProfiles, "--pace", "fast"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("--pace must be realtime or lockstep, got 'fast'"), std::string::npos) << f.output;
  f = RunToEnd({REPLAY_BINARY, "x.mcap", "--profiles", kProfiles, "--pace", "lockstep", "--loop"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("--loop does not go with --pace lockstep"), std::string::npos) << f.output;
  f = RunToEnd({RECORDER_BINARY, "--out", "x.mcap", "--profiles", kProfiles, "--ready-when", "rt/asparagus/hypotheses=0"});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.output.find("--ready-when: 'rt/asparagus/hypotheses=0' is not TOPIC or TOPIC=N with N >= 1"),
            std::string::npos)
      << f.output;
}

// 11 odometry messages 100 ms apart, replayed at rate 2: one every 50 ms; from 0.5 s on: the last 6.
TEST(ReplayTimingTest, RateAndStartOffset) {
  LoadSourceProfiles();
  TempDir dir;
  const std::string path = dir.path() + "/odometry.mcap";
  const std::string info_type = geometry_msgs::msg::TwistWithCovarianceStampedPubSubType().getName();
  {
    recording::FileSink sink(path);
    mcap::Writer w(sink);
    recording::ChannelInfo info;
    info.dds_type = info_type;
    info.qos.reliability = EndpointQos::Reliability::kReliable;
    info.qos.depth = 32;
    const uint16_t channel = w.AddChannel(0, topics::Odometry::kName, "cdr", recording::ToMetadata(info));
    for (int k = 0; k <= 10; ++k) {
      Fields f;
      const std::vector<uint8_t> bytes = testing::Serialize<topics::Odometry>(testing::MakeOdometry(k, f));
      const uint64_t t = 1'700'000'000'000'000'000ull + static_cast<uint64_t>(k) * 100'000'000ull;
      w.Write(mcap::Message{channel, static_cast<uint32_t>(k), t, t, bytes.data(), bytes.size()});
    }
    w.Close();
  }
  for (const bool offset : {false, true}) {
    const uint32_t domain = testing::TestDomainId() + (offset ? 1 : 0);
    dds::Participant participant(domain, "odometry_reader");
    std::mutex mutex;
    // Sample and the replay's write time (its source timestamp): samples written before this
    // reader matched the writer reach it as one burst of repairs when it does, so arrival times
    // measure discovery on a loaded machine, not the replay's pace.
    std::vector<std::pair<int, TimeNs>> got;
    // Reliable, as the recording's writer: nothing is lost while the reader matches it.
    EndpointQos qos;
    qos.reliability = EndpointQos::Reliability::kReliable;
    qos.depth = 32;
    dds::RawReader reader(participant, topics::Odometry::kName, info_type, qos, [&](dds::RawSample&& s, const dds::RawSampleInfo& info) {
      geometry_msgs::msg::TwistWithCovarianceStamped m;
      ASSERT_TRUE(testing::Deserialize<topics::Odometry>(s.bytes.data(), s.bytes.size(), &m));
      std::lock_guard<std::mutex> lock(mutex);
      got.emplace_back(m.header().stamp().sec() - 1000, info.source_time_ns);
    });
    std::vector<std::string> argv = {REPLAY_BINARY, path, "--domain", std::to_string(domain), "--profiles", kProfiles,
                                     "--rate", "2", "--wait-for-readers", "20", "--topics", topics::Odometry::kName};
    if (offset) argv.insert(argv.end(), {"--start-offset", "0.5"});
    const Finished f = RunToEnd(argv);
    ASSERT_EQ(f.exit_code, 0) << f.output;
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_EQ(got.size(), offset ? 6u : 11u) << f.output;
    EXPECT_EQ(got.front().first, offset ? 5 : 0);
    EXPECT_EQ(got.back().first, 10);
    // The pace: the median of the pairwise gaps per sample (Theil-Sen), which one sample written
    // late by a starved replay cannot move as it moves first-to-last.
    std::vector<double> gaps_ms;
    for (size_t i = 0; i < got.size(); ++i) {
      for (size_t j = i + 1; j < got.size(); ++j) {
        gaps_ms.push_back(ToSeconds(got[j].second - got[i].second) * 1e3 / static_cast<double>(got[j].first - got[i].first));
      }
    }
    std::nth_element(gaps_ms.begin(), gaps_ms.begin() + gaps_ms.size() / 2, gaps_ms.end());
    const double pace_ms = gaps_ms[gaps_ms.size() / 2];
    // 100 ms recorded apart at rate 2: 50 ms (rate 1 would give 100, rate 4 25).
    EXPECT_GT(pace_ms, 45.0) << f.output;
    EXPECT_LT(pace_ms, 70.0) << f.output;
  }
}


// Publishes one 600 kB tile after the other (frame_index 0, 1, ...) at about 100 Hz until destroyed.
class TileStream {
 public:
  explicit TileStream(dds::Participant& participant) : writer_(participant) {
    Fields f;
    tile_ = testing::MakeTile(0, f);
  }
  ~TileStream() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  bool Matched() { return writer_.MatchedReaders() > 0; }
  void Start() {
    thread_ = std::thread([this] {
      for (uint64_t i = 0; !stop_; ++i) {
        tile_.frame_index(i);
        writer_.Write(tile_);
        std::this_thread::sleep_for(10ms);  // pacing, not synchronisation
      }
    });
  }
  const std::vector<uint8_t>& data() const { return tile_.data(); }

 private:
  dds::Writer<topics::GroundTiles> writer_;
  asparagus_msgs::msg::GroundTile tile_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The frame indices of the tiles of `summary`, checking each one's pixels.
std::vector<uint64_t> TileIndices(const mcap::ByteSource& source, const mcap::Summary& summary,
                                  const std::vector<uint8_t>& data) {
  std::vector<uint64_t> indices;
  mcap::ReadMessages(source, summary, {}, [&](const mcap::Message& m) {
    asparagus_msgs::msg::GroundTile tile;
    EXPECT_TRUE(testing::Deserialize<topics::GroundTiles>(m.data, m.size, &tile));
    EXPECT_TRUE(tile.data() == data) << "tile " << tile.frame_index();
    indices.push_back(tile.frame_index());
    return true;
  });
  return indices;
}

bool Increasing(const std::vector<uint64_t>& v) { return std::adjacent_find(v.begin(), v.end(), std::greater_equal<>()) == v.end(); }

TEST(RecorderProcessTest, AKilledRecorderLeavesItsCompleteChunks) {
  LoadSourceProfiles();
  TempDir dir;
  const std::string path = dir.path() + "/killed.mcap", log = dir.path() + "/recorder.txt";
  const uint32_t domain = testing::TestDomainId();
  dds::Participant participant(domain, "tiles");
  TileStream tiles(participant);
  testing::ChildProcess recorder(RecorderArgs(domain, path, {"--compression", "none", "--chunk-size-mb", "1",
                                                             "--topics", topics::GroundTiles::kName}),
                                 log);
  ASSERT_TRUE(WaitUntil([&] { return tiles.Matched(); }, 20s)) << FileText(log);
  tiles.Start();
  ASSERT_TRUE(WaitUntil([&] { return FileSize(path) > 6'000'000; }, 30s)) << FileText(log);
  kill(recorder.pid(), SIGKILL);
  int status = 0;
  ASSERT_TRUE(WaitUntil([&] { return !recorder.Running(&status); }, 10s));
  ASSERT_TRUE(WIFSIGNALED(status));

  FileSource source(path);
  EXPECT_THROW(mcap::ReadSummary(source), mcap::FormatError);
  std::optional<mcap::FormatError> stopped;
  const mcap::Summary summary = mcap::RecoverSummary(source, &stopped);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_GE(summary.chunks.size(), 4u);
  const mcap::ChunkIndex& last = summary.chunks.back();
  EXPECT_GE(stopped->offset(), last.chunk_start_offset + last.chunk_length);
  const std::vector<uint64_t> indices = TileIndices(source, summary, tiles.data());
  EXPECT_GE(indices.size(), 6u);
  EXPECT_TRUE(Increasing(indices));
  const Finished check = EcosystemCheck({path, "--truncated", "--messages", std::to_string(indices.size())});
  EXPECT_EQ(check.exit_code, 0) << check.output;
  const Finished replayed = RunToEnd({REPLAY_BINARY, path, "--recover", "--rate", "20", "--domain",
                                      std::to_string(domain + 1), "--profiles", kProfiles});
  EXPECT_EQ(replayed.exit_code, 0) << replayed.output;
  EXPECT_NE(replayed.output.find("replay: " + std::to_string(indices.size()) + " messages on 1 topics"), std::string::npos)
      << replayed.output;
}

// A 4 MB tmpfs in a private mount namespace (root only): the recorder stops with the reason, and
// the file ends with its summary (the space for it was reserved with each chunk).
TEST(RecorderProcessTest, AFullDiskStopsTheRecorderWithAnIndexedFile) {
  LoadSourceProfiles();
  TempDir dir;
  const std::string small = dir.path() + "/small", copy = dir.path() + "/full.mcap", log = dir.path() + "/recorder.txt";
  std::filesystem::create_directories(small);
  const uint32_t domain = testing::TestDomainId();
  dds::Participant participant(domain, "tiles");
  TileStream tiles(participant);
  std::string command = "mount -t tmpfs -o size=4m tmpfs " + small + " || exit 77;";
  for (const std::string& a : RecorderArgs(domain, small + "/full.mcap", {"--compression", "none", "--chunk-size-mb", "0.5",
                                                                        "--topics", topics::GroundTiles::kName})) {
    command += " " + a;
  }
  command += "; rc=$?; cp " + small + "/full.mcap " + copy + "; exit $rc";
  testing::ChildProcess recorder({"/usr/bin/unshare", "--mount", "--propagation", "private", "/bin/sh", "-c", command}, log);
  ASSERT_TRUE(WaitUntil([&] { return tiles.Matched() || !recorder.Running(); }, 20s)) << FileText(log);
  tiles.Start();
  const Finished f = WaitFor(recorder, log, 60s);
  if (f.exit_code == 77) GTEST_SKIP() << "no private tmpfs (needs root): " << f.output;
  ASSERT_EQ(f.exit_code, 1) << f.output;
  EXPECT_NE(f.output.find("No space left on device"), std::string::npos) << f.output;
  EXPECT_NE(f.output.find("(the file ends with its last complete chunk and its summary)"), std::string::npos) << f.output;
  FileSource source(copy);
  EXPECT_GT(source.Size(), 3'000'000u);
  EXPECT_LE(source.Size(), 4u << 20);
  const mcap::Summary summary = mcap::ReadSummary(source);
  const std::vector<uint64_t> indices = TileIndices(source, summary, tiles.data());
  EXPECT_GE(indices.size(), 4u);
  EXPECT_TRUE(Increasing(indices));
  EXPECT_EQ(summary.statistics->message_count, indices.size());
  const Finished check = EcosystemCheck({copy});
  EXPECT_EQ(check.exit_code, 0) << check.output;
}

}  // namespace
}  // namespace asparagus
