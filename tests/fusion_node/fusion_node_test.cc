// fusion_node as a process over real DDS: tiles of the simulated bed (rendered, through the camera
// library) give the hypotheses the fusion library computes from them; a withheld camera gives a
// degraded instant; malformed tiles are dropped and counted while the node keeps working.
#include <gtest/gtest.h>
#include <google/protobuf/text_format.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>

#include "camera_node/camera_pipeline.h"
#include "camera_node/learned_model.pb.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/msg_conversions.h"
#include "common/rig.h"
#include "common/topics.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/hypotheses.h"
#include "fusion_node/tile_sync.h"
#include "sim/render.h"
#include "sim/sequence.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::TempDir;
using testing::WaitUntil;

constexpr int kInstants = 3;

struct Bed {
  sim::Simulation simulation;
  std::vector<std::vector<GroundTile>> tiles;  // [instant][camera]
};

// Three instants of the lab bed, through the camera library, 3 cameras at 640x480.
const Bed& LabBed() {
  static const Bed bed = [] {
    sim::SimOptions options = sim::PresetOptions("lab");
    options.rig.width_px = 640;
    options.rig.height_px = 480;
    options.num_frames = kInstants;
    options.render.aa_per_axis = 1;
    Bed b{sim::MakeSimulation(options), {}};
    sim::Renderer renderer(b.simulation.scene, b.simulation.rig, options.render);
    const GroundGrid tile_grid = ToTileGrid(b.simulation.rig.ground_region());
    // camera_node's LEARNED map with learned_sim.pbtxt, the model fusion's figures were tuned on.
    const auto model = LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
    std::vector<std::unique_ptr<camera::CameraPipeline>> pipelines;
    for (const auto& cam : b.simulation.rig.camera()) {
      pipelines.push_back(std::make_unique<camera::CameraPipeline>(
          camera::ProbabilityMapper(config::LEARNED, config::MapOptions(), &model),
          camera::GroundWarp::Build(camera::NominalCalibration(b.simulation.rig, cam.id()), tile_grid,
                                    camera::kMapBinning)));
    }
    for (int t = 0; t < kInstants; ++t) {
      std::vector<GroundTile> instant;
      for (int c = 0; c < b.simulation.rig.camera_size(); ++c) {
        Frame frame;
        frame.camera_id = b.simulation.rig.camera(c).id();
        frame.trigger_stamp_ns = b.simulation.frames[t].stamp_ns;
        frame.frame_index = static_cast<uint64_t>(t);
        frame.pixel_format = b.simulation.rig.camera(c).pixel_format();
        frame.raw = renderer.Render(b.simulation.frames[t], c).raw;
        pipelines[c]->Process(frame, &instant.emplace_back());
      }
      b.tiles.push_back(std::move(instant));
    }
    return b;
  }();
  return bed;
}

config::FusionNodeConfig ShippedFusionConfig() {
  return LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
}

class FusionNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::LoadSourceProfiles();
    domain_ = testing::TestDomainId();
    std::string rig_text;
    google::protobuf::TextFormat::PrintToString(LabBed().simulation.rig, &rig_text);
    dir_.Write("rig.pbtxt", rig_text);
    config::FusionNodeConfig config = ShippedFusionConfig();
    config.set_rig_file("rig.pbtxt");
    config.mutable_dds()->set_domain_id(domain_);
    config.mutable_dds()->clear_profiles_file();
    config.mutable_dds()->add_profiles_file(ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml");
    config.mutable_dds()->add_profiles_file(ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml");
    // Long enough for a resent tile to complete its instant, and kept so.
    config.set_sync_wait_s(1.0);
    config.clear_adaptive_wait();
    config.set_diagnostics_rate_hz(20);
    std::string text;
    google::protobuf::TextFormat::PrintToString(config, &text);
    const std::string path = dir_.Write("fusion_node.pbtxt", text);

    participant_ = std::make_unique<dds::Participant>(domain_, "fusion_node_test");
    // One writer per camera, as with one camera_node per camera.
    for (int c = 0; c < 3; ++c) writers_.push_back(std::make_unique<dds::Writer<topics::GroundTiles>>(*participant_));
    hypotheses_ = std::make_unique<dds::Reader<topics::Hypotheses>>(*participant_, [this](const auto& m, const auto&) {
      std::lock_guard<std::mutex> lock(mutex_);
      received_[FromMsgTime(m.header().stamp())] = m;
    });
    diagnostics_ = std::make_unique<dds::Reader<topics::Diagnostics>>(*participant_, [this](const auto& a, const auto&) {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& s : a.status()) {
        if (s.name() != "fusion_node") continue;
        for (const auto& kv : s.values()) figures_[kv.key()] = std::stod(kv.value());
      }
    });
    node_ = std::make_unique<ChildProcess>(std::vector<std::string>{FUSION_NODE_BINARY, path}, dir_.path() + "/log");
    ASSERT_TRUE(WaitUntil([&] {
      for (const auto& w : writers_) {
        if (w->MatchedReaders() == 0) return false;
      }
      return hypotheses_->MatchedWriters() > 0;
    }, 20s))
        << "fusion_node did not join";
    // Samples written right after matching can be lost while the transport settles; send tiles of
    // an unknown camera until the node has counted one, so the tests start on a live path.
    auto probe = ToMsg(LabBed().tiles[0][0]);
    probe.camera_id("probe");
    ASSERT_TRUE(WaitUntil([&] {
      writers_[0]->Write(probe);
      return Figure("tiles_unknown_camera") >= 1;
    }, 20s, 100ms)) << "fusion_node does not receive tiles";
    probes_ = Figure("tiles_unknown_camera");
  }

  void TearDown() override {
    const int status = node_->Stop();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "fusion_node did not stop cleanly";
    if (HasFailure()) {
      std::ifstream log(dir_.path() + "/log");
      std::cerr << "fusion_node log:\n" << log.rdbuf();
    }
  }

  // Each camera's tile through its own writer.
  void Send(const std::vector<GroundTile>& tiles) {
    for (size_t c = 0; c < tiles.size(); ++c) ASSERT_TRUE(writers_[c]->Write(ToMsg(tiles[c])));
  }
  void Send(size_t camera, const asparagus_msgs::msg::GroundTile& tile) { ASSERT_TRUE(writers_[camera]->Write(tile)); }

  // Best effort may lose a sample while a writer is still unknown to the reader: sends the tiles
  // of one instant again until its hypotheses arrive (repeats are dropped as late or duplicate).
  std::optional<asparagus_msgs::msg::HypothesisArray> SendUntilFused(const std::vector<GroundTile>& tiles,
                                                                    size_t cameras) {
    std::optional<asparagus_msgs::msg::HypothesisArray> out;
    const TimeNs stamp = tiles[0].trigger_stamp_ns;
    for (int attempt = 0; attempt < 40 && !out; ++attempt) {
      for (size_t c = 0; c < cameras; ++c) Send(c, ToMsg(tiles[c]));
      out = Await(stamp, 500ms);
    }
    return out;
  }

  // The hypotheses of one instant, waiting for them with a deadline.
  std::optional<asparagus_msgs::msg::HypothesisArray> Await(TimeNs stamp,
                                                           std::chrono::milliseconds timeout = 10s) {
    std::optional<asparagus_msgs::msg::HypothesisArray> out;
    WaitUntil([&] {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = received_.find(stamp);
      if (it != received_.end()) out = it->second;
      return out.has_value();
    }, timeout);
    return out;
  }
  double Figure(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = figures_.find(key);
    return it == figures_.end() ? -1 : it->second;
  }

  TempDir dir_;
  uint32_t domain_ = 0;
  std::unique_ptr<dds::Participant> participant_;
  std::vector<std::unique_ptr<dds::Writer<topics::GroundTiles>>> writers_;
  std::unique_ptr<dds::Reader<topics::Hypotheses>> hypotheses_;
  std::unique_ptr<dds::Reader<topics::Diagnostics>> diagnostics_;
  std::mutex mutex_;
  std::map<TimeNs, asparagus_msgs::msg::HypothesisArray> received_;
  std::map<std::string, double> figures_;
  std::unique_ptr<ChildProcess> node_;
  double probes_ = 0;
};

TEST_F(FusionNodeTest, HypothesesOverDdsEqualTheLibrarysOnTheSameTiles) {
  const Bed& bed = LabBed();
  const config::Rig& rig = bed.simulation.rig;
  fusion::HypothesisFinder finder(fusion::ToHypothesisOptions(ShippedFusionConfig().hypotheses()),
                                  ToGroundGrid(rig.ground_region()));
  int total = 0;
  for (int t = 0; t < kInstants; ++t) {
    const auto got = SendUntilFused(bed.tiles[t], 3);
    ASSERT_TRUE(got.has_value()) << "no hypotheses for instant " << t << "; tiles accepted " << Figure("tiles_accepted")
                                 << ", dropped " << Figure("tiles_dropped") << ", instants " << Figure("instants");
    EXPECT_EQ(got->camera_ids().size(), 3u) << "accepted " << Figure("tiles_accepted") << " late " << Figure("tiles_late")
        << " dup " << Figure("tiles_duplicate") << " ooo " << Figure("tiles_out_of_order") << " size " << Figure("tiles_wrong_size")
        << " geom " << Figure("tiles_bad_geometry") << " calib " << Figure("tiles_unknown_calibration");
    fusion::Instant instant;
    instant.stamp_ns = bed.simulation.frames[t].stamp_ns;
    for (const GroundTile& tile : bed.tiles[t]) instant.tiles.push_back(tile);
    const fusion::FusionResult expected = finder.Find(instant);
    ASSERT_EQ(got->hypotheses().size(), expected.hypotheses.size()) << "instant " << t;
    for (size_t i = 0; i < expected.hypotheses.size(); ++i) {
      EXPECT_EQ(got->hypotheses()[i].base_rig().x(), expected.hypotheses[i].base_rig.x());
      EXPECT_EQ(got->hypotheses()[i].base_rig().y(), expected.hypotheses[i].base_rig.y());
      EXPECT_EQ(got->hypotheses()[i].stem_length_m(), expected.hypotheses[i].stem_length_m);
      EXPECT_EQ(got->hypotheses()[i].stem_length_variance_m2(), expected.hypotheses[i].stem_length_variance_m2);
      EXPECT_EQ(got->hypotheses()[i].stem_length_is_lower_bound(), expected.hypotheses[i].stem_length_is_lower_bound);
    }
    total += static_cast<int>(expected.hypotheses.size());
  }
  // The lab bed has spears in view: the comparison is not of empty lists.
  EXPECT_GT(total, 0);
}

TEST_F(FusionNodeTest, WithheldCameraGivesADegradedInstant) {
  const Bed& bed = LabBed();
  const auto got = SendUntilFused(bed.tiles[0], 2);
  ASSERT_TRUE(got.has_value()) << "a missing camera stalled the node";
  EXPECT_EQ(got->camera_ids().size(), 2u);
  EXPECT_TRUE(WaitUntil([&] { return Figure("instants_degraded") >= 1; }, 10s));
}

TEST_F(FusionNodeTest, MalformedTilesAreDroppedAndCounted) {
  const Bed& bed = LabBed();
  auto short_data = ToMsg(bed.tiles[0][0]);
  short_data.data().resize(short_data.data().size() - 7);
  auto nan_origin = ToMsg(bed.tiles[0][1]);
  nan_origin.region().origin_x_m(std::nan(""));
  auto wide_footprint = ToMsg(bed.tiles[0][1]);
  ASSERT_FALSE(wide_footprint.seen().empty());
  wide_footprint.seen().back().end(static_cast<uint16_t>(wide_footprint.region().width_px() + 1));
  auto unknown_camera = ToMsg(bed.tiles[0][2]);
  unknown_camera.camera_id("cam7");
  auto unknown_version = ToMsg(bed.tiles[0][2]);
  unknown_version.calibration_version(42);
  Send(0, short_data);
  Send(1, nan_origin);
  Send(1, wide_footprint);
  Send(2, unknown_camera);
  Send(2, unknown_version);
  ASSERT_TRUE(WaitUntil([&] {
    return Figure("tiles_wrong_size") >= 2 && Figure("tiles_bad_geometry") >= 1 &&
           Figure("tiles_unknown_camera") >= probes_ + 1 && Figure("tiles_unknown_calibration") >= 1;
  }, 10s)) << "wrong_size " << Figure("tiles_wrong_size") << ", bad_geometry " << Figure("tiles_bad_geometry");
  // A good instant afterwards is fused as usual, and a repeated tile of it is a duplicate.
  const auto got = SendUntilFused(bed.tiles[1], 3);
  Send(0, ToMsg(bed.tiles[1][0]));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->camera_ids().size(), 3u);
  EXPECT_TRUE(WaitUntil([&] { return Figure("tiles_duplicate") + Figure("tiles_late") >= 1; }, 10s));
  EXPECT_TRUE(node_->Running());
}

}  // namespace
}  // namespace asparagus
