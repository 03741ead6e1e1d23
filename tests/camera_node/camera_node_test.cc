// camera_node as a process: frames of the simulated bed served by a real GigE Vision camera (Aravis
// fake camera on a private loopback) become tiles over real DDS, identical to what the camera
// library computes from the same frames; a camera that disappears mid-stream is reconnected.
#include <gtest/gtest.h>
#include <google/protobuf/text_format.h>

#include <atomic>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/wait.h>
#include <mutex>

#include "camera_node/camera_pipeline.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/msg_conversions.h"
#include "common/rig.h"
#include "common/topics.h"
#include "sim/gige/camera_server.h"
#include "sim/render.h"
#include "sim/sequence.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::TempDir;
using testing::WaitUntil;

constexpr int kFrames = 12;

struct Bed {
  sim::Simulation simulation;
  std::shared_ptr<sim::gige::InMemoryFrames> frames;
};

// A short lab sequence seen by one 640x480 Bayer camera.
const Bed& LabBed() {
  static const Bed bed = [] {
    sim::SimOptions options = sim::PresetOptions("lab");
    options.rig.num_cameras = 1;
    options.rig.width_px = 640;
    options.rig.height_px = 480;
    options.num_frames = kFrames;
    options.render.aa_per_axis = 1;
    Bed b{sim::MakeSimulation(options), nullptr};
    std::vector<TimeNs> stamps;
    for (const auto& f : b.simulation.frames) stamps.push_back(f.stamp_ns);
    b.frames = std::make_shared<sim::gige::InMemoryFrames>(1, stamps);
    sim::Renderer renderer(b.simulation.scene, b.simulation.rig, options.render);
    for (int t = 0; t < kFrames; ++t) b.frames->Set(0, t, renderer.Render(b.simulation.frames[t], 0).raw);
    return b;
  }();
  return bed;
}

// The rig of the bed with its camera reached through Aravis at `address`.
std::string RigText(const std::string& address) {
  config::Rig rig = LabBed().simulation.rig;
  config::Camera* cam = rig.mutable_camera(0);
  cam->mutable_aravis()->set_serial(cam->id());
  cam->mutable_aravis()->set_address(address);
  cam->mutable_aravis()->set_packet_size_bytes(8000);
  std::string text;
  google::protobuf::TextFormat::PrintToString(rig, &text);
  return text;
}

std::string NodeConfigText(uint32_t domain) {
  return "rig_file: \"rig.pbtxt\"\ncamera_id: \"cam0\"\n"
         "dds { domain_id: " + std::to_string(domain) +
         " profiles_file: \"" ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml\""
         " profiles_file: \"" ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml\" }\n"
         "map_method: CHROMA\nfeatures_rate_hz: 0\ndiagnostics_rate_hz: 20\n"
         "features { max_keypoints: 800 grid_cols: 8 grid_rows: 6 fast_threshold: 10 pyramid_levels: 4 }\n";
}

struct Received {
  std::mutex mutex;
  std::map<TimeNs, asparagus_msgs::msg::GroundTile> by_stamp;
  std::atomic<int> count{0};
  std::atomic<TimeNs> last_stamp{0};
  std::atomic<uint64_t> reconnects{0};
  std::atomic<bool> reconnecting{false};
  std::atomic<uint64_t> calibrations_rejected{0};
};

class CameraNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::LoadSourceProfiles();
    domain_ = testing::TestDomainId();
    dir_.Write("rig.pbtxt", RigText("127.0.0.2"));
    config_ = dir_.Write("camera_node.pbtxt", NodeConfigText(domain_));
    participant_ = std::make_unique<dds::Participant>(domain_, "camera_node_test");
    tiles_ = std::make_unique<dds::Reader<topics::GroundTiles>>(*participant_, [this](const auto& tile, const auto&) {
      std::lock_guard<std::mutex> lock(got_.mutex);
      got_.by_stamp[FromMsgTime(tile.header().stamp())] = tile;
      got_.last_stamp = FromMsgTime(tile.header().stamp());
      got_.count += 1;
    });
    diagnostics_ = std::make_unique<dds::Reader<topics::Diagnostics>>(*participant_, [this](const auto& array, const auto&) {
      for (const auto& status : array.status()) {
        for (const auto& kv : status.values()) {
          if (kv.key() == "reconnects") got_.reconnects = std::stoull(kv.value());
          if (kv.key() == "source_state") got_.reconnecting = kv.value() == "reconnecting";
          if (kv.key() == "calibrations_rejected") got_.calibrations_rejected = std::stoull(kv.value());
        }
      }
    });
    node_ = std::make_unique<ChildProcess>(std::vector<std::string>{CAMERA_NODE_BINARY, config_},
                                           dir_.path() + "/camera_node.log");
  }

  // Serves the bed once the node's tile writer has matched our reader, so that no tile of the
  // first lap is lost to discovery.
  void StartCamera() {
    ASSERT_TRUE(WaitUntil([&] { return tiles_->MatchedWriters() > 0; }, 20s)) << "camera_node did not join";
    const config::Camera& cam = LabBed().simulation.rig.camera(0);
    server_ = std::make_unique<sim::gige::CameraServer>(
        std::vector<sim::gige::CameraSpec>{{cam.id(), "127.0.0.2", cam.width_px(), cam.height_px(), cam.pixel_format()}},
        LabBed().frames, sim::gige::ServerOptions{55.0, true});
  }

  void TearDown() override {
    if (node_) {
      int status = node_->Stop();
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "camera_node did not stop cleanly";
    }
    if (HasFailure()) {
      std::ifstream log(dir_.path() + "/camera_node.log");
      std::cerr << "camera_node log:\n" << log.rdbuf();
    }
  }

  TempDir dir_;
  uint32_t domain_ = 0;
  std::string config_;
  std::unique_ptr<sim::gige::CameraServer> server_;
  std::unique_ptr<dds::Participant> participant_;
  Received got_;
  std::unique_ptr<dds::Reader<topics::GroundTiles>> tiles_;
  std::unique_ptr<dds::Reader<topics::Diagnostics>> diagnostics_;
  std::unique_ptr<ChildProcess> node_;
};

TEST_F(CameraNodeTest, TilesFromAGigECameraMatchTheLibraryBitForBit) {
  StartCamera();
  ASSERT_TRUE(WaitUntil([&] { return got_.count >= 2 * kFrames; }, 30s)) << got_.count << " tiles";
  EXPECT_TRUE(node_->Running());

  // The same frames through the library in this process.
  const config::Rig& rig = LabBed().simulation.rig;
  camera::CameraPipeline pipeline(
      camera::ProbabilityMapper(config::CHROMA, config::MapOptions()),
      camera::GroundWarp::Build(camera::NominalCalibration(rig, "cam0"), ToTileGrid(rig.ground_region()),
                                camera::kMapBinning));
  std::lock_guard<std::mutex> lock(got_.mutex);
  int compared = 0;
  std::vector<int> missing;
  // The first lap's stamps are the sequence's own (later laps are shifted by whole laps).
  for (int t = 0; t < kFrames; ++t) {
    auto it = got_.by_stamp.find(LabBed().simulation.frames[t].stamp_ns);
    if (it == got_.by_stamp.end()) {
      missing.push_back(t);
      continue;
    }
    const auto& tile = it->second;
    Frame frame;
    frame.camera_id = "cam0";
    frame.trigger_stamp_ns = it->first;
    frame.pixel_format = config::BAYER_RG8;
    frame.raw = *LabBed().frames->Frame(0, t);
    GroundTile expected;
    pipeline.Process(frame, &expected);
    EXPECT_EQ(tile.camera_id(), "cam0");
    EXPECT_EQ(tile.calibration_version(), 0u);
    EXPECT_EQ(tile.region().width_px(), static_cast<uint32_t>(expected.grid.width_px));
    EXPECT_EQ(tile.region().height_px(), static_cast<uint32_t>(expected.grid.height_px));
    EXPECT_DOUBLE_EQ(tile.region().origin_x_m(), expected.grid.origin_x_m);
    EXPECT_NEAR(tile.camera_position_rig().z(), rig.camera(0).t_rig_cam().translation_m().z(), 1e-12);
    ASSERT_EQ(tile.data().size(), expected.probability.total());
    EXPECT_EQ(0, std::memcmp(tile.data().data(), expected.probability.data, expected.probability.total())) << "trigger " << t;
    ++compared;
  }
  // Most of the first lap arrives; on a loaded machine a frame can be lost on the way (an incomplete
  // GigE buffer, counted in the node's diagnostics), but never altered.
  EXPECT_GE(compared, kFrames / 2) << "missing: " << ::testing::PrintToString(missing);
}

TEST_F(CameraNodeTest, NodeReconnectsWhenTheCameraDisappears) {
  StartCamera();
  ASSERT_TRUE(WaitUntil([&] { return got_.count >= 10; }, 30s)) << got_.count << " tiles";
  server_->StopCamera(0);
  ASSERT_TRUE(WaitUntil([&] { return got_.reconnecting.load(); }, 20s)) << "no reconnecting state in diagnostics";
  const int before = got_.count;
  server_->StartCamera(0);
  ASSERT_TRUE(WaitUntil([&] { return got_.count >= before + 10; }, 60s)) << "tiles did not resume";
  EXPECT_TRUE(WaitUntil([&] { return got_.reconnects >= 1; }, 10s)) << "reconnect not counted";
  EXPECT_TRUE(node_->Running());
}

// Calibrations the node cannot use (none of its camera; its camera without a focal length) are
// counted in its diagnostics, and its tiles go on with the calibration it holds.
TEST_F(CameraNodeTest, CalibrationsItCannotUseAreCountedAndTheTilesGoOn) {
  StartCamera();
  ASSERT_TRUE(WaitUntil([&] { return got_.count >= 5; }, 30s)) << got_.count << " tiles";
  dds::Writer<topics::Calibration> writer(*participant_);
  ASSERT_TRUE(WaitUntil([&] { return writer.MatchedReaders() > 0; }, 20s)) << "camera_node's calibration reader";
  RigCalibration other;
  other.version = 1;
  other.cameras = {camera::NominalCalibration(LabBed().simulation.rig, "cam0")};
  other.cameras[0].camera_id = "cam9";
  writer.Write(ToMsg(other));
  ASSERT_TRUE(WaitUntil([&] { return got_.calibrations_rejected >= 1; }, 20s)) << "a calibration without cam0";
  RigCalibration malformed = other;
  malformed.version = 2;
  malformed.cameras[0].camera_id = "cam0";
  asparagus_msgs::msg::RigCalibration msg = ToMsg(malformed);
  msg.cameras()[0].fx_px(0);
  writer.Write(msg);
  ASSERT_TRUE(WaitUntil([&] { return got_.calibrations_rejected >= 2; }, 20s)) << "cam0 without a focal length";
  const int before = got_.count;
  ASSERT_TRUE(WaitUntil([&] { return got_.count >= before + 5; }, 30s)) << "tiles did not go on";
  std::lock_guard<std::mutex> lock(got_.mutex);
  EXPECT_EQ(got_.by_stamp.rbegin()->second.calibration_version(), 0u);
  EXPECT_EQ(got_.calibrations_rejected, 2u);
  EXPECT_TRUE(node_->Running());
}

TEST(CameraNodeConfigTest, UnknownCameraIdExitsWithCode2) {
  TempDir dir;
  dir.Write("rig.pbtxt", RigText("127.0.0.2"));
  std::string text = NodeConfigText(testing::TestDomainId());
  text.replace(text.find("\"cam0\""), 6, "\"cam9\"");
  const std::string config = dir.Write("camera_node.pbtxt", text);
  ChildProcess node({CAMERA_NODE_BINARY, config}, dir.path() + "/log");
  int status = 0;
  ASSERT_TRUE(WaitUntil([&] { return !node.Running(&status); }, 20s));
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream log(dir.path() + "/log");
  std::stringstream s;
  s << log.rdbuf();
  EXPECT_NE(s.str().find("camera_id: camera 'cam9' is not in"), std::string::npos) << s.str();
}

// A recording source that is not a frame recording: the node exits 1 (the capture failed), naming
// the file and the reason, and never crashes.
TEST(CameraNodeConfigTest, AForeignRecordingSourceExitsWith1NamingTheFileAndReason) {
  TempDir dir;
  config::Rig rig = LabBed().simulation.rig;
  rig.mutable_camera(0)->mutable_recording()->set_path("frames.mcap");
  rig.mutable_camera(0)->mutable_recording()->set_realtime(false);
  std::string rig_text;
  google::protobuf::TextFormat::PrintToString(rig, &rig_text);
  dir.Write("rig.pbtxt", rig_text);
  dir.Write("frames.mcap", "\x89MCAP0\r\n but nothing else");
  const std::string config = dir.Write("camera_node.pbtxt", NodeConfigText(testing::TestDomainId()));
  ChildProcess node({CAMERA_NODE_BINARY, config}, dir.path() + "/log");
  int status = 0;
  ASSERT_TRUE(WaitUntil([&] { return !node.Running(&status); }, 20s));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream log(dir.path() + "/log");
  std::stringstream s;
  s << log.rdbuf();
  EXPECT_NE(s.str().find("capture failed: "), std::string::npos) << s.str();
  EXPECT_NE(s.str().find("/frames.mcap: offset "), std::string::npos) << s.str();
}

}  // namespace
}  // namespace asparagus

int main(int argc, char** argv) {
  std::string error;
  if (!asparagus::sim::gige::EnterPrivateLoopback(4, &error)) {
    std::fprintf(stderr, "cannot make a private network for the camera tests: %s\n", error.c_str());
    return 1;
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
