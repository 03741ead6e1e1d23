// calib_node as a process over real DDS: features of a rendered lab sequence (as camera_node sends
// them) from a perturbed nominal start give calibration version 1 close to the simulator truth;
// it is persisted and republished to a late joiner after a restart; a camera that never sends
// gives no version and a reason; malformed features are dropped and counted; a bad state file is
// reported and ignored; a full disk is reported and the last good state kept; a bad config exits
// with code 2.
//
// Features: lab preset, 8 instants at 5 Hz rendered at 1024 x 768 BAYER_RG8, turned grey as
// camera_node does, with the deployed feature
// options (calib_node/test/rendered.h, the sequence of calib_sim_test).
#include <gtest/gtest.h>
#include <google/protobuf/text_format.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "calib_node/test/rendered.h"
#include "calib_node/test/synthetic.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/feature_msgs.h"
#include "common/msg_conversions.h"
#include "common/rig.h"
#include "common/topics.h"
#include "sim/sequence.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::TempDir;
using testing::WaitUntil;

constexpr double kDeg = M_PI / 180;
constexpr int kInstants = 8;

// The simulator's lab rig at the size the features are rendered at (cheap: nothing rendered).
const config::Rig& TrueRig() {
  static const config::Rig rig = [] {
    sim::SimOptions s = sim::PresetOptions("lab");
    s.rig.width_px = calib::test::RenderedOptions().width_px;
    s.rig.height_px = calib::test::RenderedOptions().height_px;
    s.rig.pixel_format = config::BAYER_RG8;
    s.num_frames = 1;
    return sim::MakeSimulation(s).rig;
  }();
  return rig;
}

// The rig config the node is given: as calib_sim_test, the truth displaced by up to 1.5 deg and
// 10 mm per camera.
const config::Rig& StartRig() {
  static const config::Rig rig = PerturbedRig(TrueRig(), 1.5, 0.01, 3);
  return rig;
}

// Rendered once per test process, only by the tests that send features.
const calib::test::Rendered& LabFeatures() {
  static const calib::test::Rendered r = [] {
    calib::test::RenderedOptions ro;
    ro.preset = "lab";
    ro.bayer = true;
    ro.num_instants = kInstants;
    return calib::test::RenderInstants(ro);
  }();
  return r;
}

// A received calibration's poses and ground plane as the library's type, to compare with the truth
// and the state file.
calib::Calibration ToLibraryCalibration(const asparagus_msgs::msg::RigCalibration& m) {
  const RigCalibration r = FromMsg(m);
  calib::Calibration c;
  c.version = r.version;
  c.stamp_ns = r.stamp_ns;
  for (const CameraCalibration& camera : r.cameras) {
    calib::CameraPose p;
    p.camera_id = camera.camera_id;
    p.T_rig_cam = camera.T_rig_cam;
    p.reprojection_rms_px = camera.reprojection_rms_px;
    c.cameras.push_back(p);
  }
  c.ground_plane = {r.ground_plane_rig.a, r.ground_plane_rig.b, r.ground_plane_rig.c_m};
  return c;
}

std::string Text(const google::protobuf::Message& m) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(m, &text);
  return text;
}

class CalibNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::LoadSourceProfiles();
    domain_ = testing::TestDomainId();
    dir_.Write("rig.pbtxt", Text(StartRig()));
    config_.set_rig_file("rig.pbtxt");
    config_.mutable_dds()->set_domain_id(domain_);
    config_.mutable_dds()->add_profiles_file(ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml");
    config_.mutable_dds()->add_profiles_file(ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml");
    // In a folder that does not exist yet: the node creates it.
    config_.set_state_file("state/calibration.pbtxt");
    // 8 instants at 5 Hz per solve: 1 Hz lets every instant through (the node feeds at most
    // solve_rate_hz * instants_per_solve instants per second).
    config_.set_solve_rate_hz(1);
    config_.set_diagnostics_rate_hz(20);
    *config_.mutable_solve() = calib::test::RenderedSolveOptions(TrueRig());
    config_path_ = dir_.Write("calib_node.pbtxt", Text(config_));

    participant_ = std::make_unique<dds::Participant>(domain_, "calib_node_test");
    for (int c = 0; c < TrueRig().camera_size(); ++c) {
      writers_.push_back(std::make_unique<dds::Writer<topics::CalibFeatures>>(*participant_));
    }
    calibrations_ = std::make_unique<dds::Reader<topics::Calibration>>(*participant_, [this](const auto& m, const auto&) {
      std::lock_guard<std::mutex> lock(mutex_);
      received_.push_back(m);
    });
    diagnostics_ = std::make_unique<dds::Reader<topics::Diagnostics>>(*participant_, [this](const auto& a, const auto&) {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& st : a.status()) {
        if (st.name() != "calib_node") continue;
        message_ = st.message();
        for (const auto& kv : st.values()) figures_[kv.key()] = kv.value();
      }
    });
  }

  void TearDown() override {
    if (node_) StopNode();
    if (HasFailure()) {
      std::ifstream log(dir_.path() + "/log");
      std::cerr << "calib_node log:\n" << log.rdbuf();
    }
  }

  // Starts calib_node and waits until it receives features (a probe of an unknown camera is
  // dropped and counted: the path from the writers to the node is live).
  void StartNode() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      figures_.clear();
    }
    node_ = std::make_unique<ChildProcess>(std::vector<std::string>{CALIB_NODE_BINARY, config_path_},
                                           dir_.path() + "/log");
    ASSERT_TRUE(WaitUntil([&] {
      for (const auto& w : writers_) {
        if (w->MatchedReaders() == 0) return false;
      }
      return Figure("features_received") >= 0;
    }, 20s)) << "calib_node did not join";
    const double before = Figure("features_dropped");
    CameraFeatures probe;
    probe.camera_id = "probe";
    probe.stamp_ns = 1;
    ASSERT_TRUE(writers_[0]->Write(ToMsg(probe)));
    ASSERT_TRUE(WaitUntil([&] { return Figure("features_dropped") > before; }, 10s)) << "calib_node does not receive features";
  }

  void StopNode() {
    const int status = node_->Stop(30s);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "calib_node did not stop cleanly";
    node_.reset();
  }

  // Every camera's features through its own writer, as with one camera_node per camera.
  void SendSequence(const std::vector<std::string>& silent = {}) {
    for (const InstantFeatures& instant : LabFeatures().instants) {
      for (const CameraFeatures& f : instant.cameras) {
        if (std::find(silent.begin(), silent.end(), f.camera_id) != silent.end()) continue;
        ASSERT_TRUE(writers_[static_cast<size_t>(CameraIndex(f.camera_id))]->Write(ToMsg(f)));
      }
    }
  }

  int CameraIndex(const std::string& id) const {
    const config::Rig& rig = TrueRig();
    for (int c = 0; c < rig.camera_size(); ++c) {
      if (rig.camera(c).id() == id) return c;
    }
    return -1;
  }

  double Figure(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = figures_.find(key);
    return it == figures_.end() ? -1 : std::stod(it->second);
  }
  std::string Value(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = figures_.find(key);
    return it == figures_.end() ? "" : it->second;
  }
  std::optional<asparagus_msgs::msg::RigCalibration> AwaitVersion(uint32_t version, std::chrono::milliseconds timeout) {
    std::optional<asparagus_msgs::msg::RigCalibration> out;
    WaitUntil([&] {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& m : received_) {
        if (m.version() == version) out = m;
      }
      return out.has_value();
    }, timeout, 20ms);
    return out;
  }
  size_t Received() {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_.size();
  }

  TempDir dir_;
  uint32_t domain_ = 0;
  config::CalibNodeConfig config_;
  std::string config_path_;
  std::unique_ptr<dds::Participant> participant_;
  std::vector<std::unique_ptr<dds::Writer<topics::CalibFeatures>>> writers_;
  std::unique_ptr<dds::Reader<topics::Calibration>> calibrations_;
  std::unique_ptr<dds::Reader<topics::Diagnostics>> diagnostics_;
  std::mutex mutex_;
  std::vector<asparagus_msgs::msg::RigCalibration> received_;
  std::map<std::string, std::string> figures_;
  std::string message_;
  std::unique_ptr<ChildProcess> node_;
};

void ExpectSamePoses(const calib::Calibration& a, const calib::Calibration& b, double tolerance) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const calib::CameraPose& p : a.cameras) {
    const calib::CameraPose* q = b.Find(p.camera_id);
    ASSERT_NE(q, nullptr) << p.camera_id;
    const auto [dp, dr] = calib::PoseDifference(p.T_rig_cam, q->T_rig_cam);
    EXPECT_LT(dp, tolerance) << p.camera_id;
    EXPECT_LT(dr, tolerance) << p.camera_id;
  }
}

TEST_F(CalibNodeTest, FirstCalibrationIsPublishedPersistedAndRepublishedAfterRestart) {
  const calib::test::Rendered& features = LabFeatures();
  ASSERT_EQ(Text(features.truth), Text(TrueRig()));
  StartNode();
  // The nominal calibration (version 0) is never published.
  EXPECT_EQ(Received(), 0u);
  EXPECT_EQ(Figure("calibration_version"), 0);
  SendSequence();
  const auto first = AwaitVersion(1, 60s);
  ASSERT_TRUE(first.has_value()) << "no calibration version 1; diagnostics: " << message_ << "; last result "
                                 << Value("last_result") << "; instants fed " << Figure("instants_fed");
  // Every rig camera, with the rig config's intrinsics.
  ASSERT_EQ(first->cameras().size(), 3u);
  for (int c = 0; c < 3; ++c) {
    const auto& mc = first->cameras()[static_cast<size_t>(c)];
    const config::Camera& rc = StartRig().camera(c);
    EXPECT_EQ(mc.camera_id(), rc.id());
    EXPECT_EQ(mc.width_px(), rc.width_px());
    EXPECT_EQ(mc.fx_px(), rc.intrinsics().fx_px());
    EXPECT_EQ(mc.cy_px(), rc.intrinsics().cy_px());
    EXPECT_EQ(mc.distortion()[0], rc.intrinsics().distortion(0));
    EXPECT_GT(mc.reprojection_rms_px(), 0);
  }
  EXPECT_EQ(FromMsgTime(first->header().stamp()), features.instants.back().stamp_ns);
  EXPECT_GT(first->reprojection_rms_px(), 0);
  EXPECT_LT(first->reprojection_rms_px(), config_.solve().max_reprojection_rms_px());
  EXPECT_GE(first->ground_plane().points_used(), config_.solve().min_ground_points());

  // Against the simulator truth, with issue 7's limits (measured in calib_sim_test for this start,
  // seed 3, version 1 (one solve): 0.59 mm, 0.068 deg, 0.060 deg, 0.43 mm; the node runs the same
  // library on the same features).
  const calib::Calibration got = ToLibraryCalibration(*first);
  const calib::test::Errors e = calib::test::Compare(got, features.truth);
  std::printf("calib_node version 1: position %.3f mm, rotation %.4f deg, ground normal %.4f deg, height %.3f mm, "
              "reprojection %.3f px\n",
              e.position_m * 1e3, e.rotation_rad / kDeg, e.normal_rad / kDeg, e.height_m * 1e3,
              first->reprojection_rms_px());
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  EXPECT_LT(e.normal_rad, 0.1 * kDeg);
  EXPECT_LT(e.height_m, 0.001);
  ASSERT_TRUE(WaitUntil([&] { return Figure("calibration_version") == 1; }, 5s));
  std::printf("solve in calib_node: %.0f ms\n", Figure("last_solve_ms"));
  EXPECT_EQ(Figure("accepted"), 1);
  EXPECT_EQ(Figure("instants_fed"), kInstants);
  EXPECT_EQ(Figure("instants_complete"), kInstants);
  EXPECT_EQ(Figure("instants_skipped_rate"), 0);

  // Persisted: the state file holds version 1, no temporary file is left.
  const std::string state = dir_.path() + "/state/calibration.pbtxt";
  ASSERT_TRUE(std::filesystem::exists(state));
  EXPECT_FALSE(std::filesystem::exists(state + ".tmp"));
  std::stringstream text;
  text << std::ifstream(state).rdbuf();
  const calib::Result<calib::Calibration> saved = calib::LoadCalibration(text.str(), state, StartRig());
  ASSERT_TRUE(saved.ok()) << saved.reason();
  EXPECT_EQ(saved.value().version, 1u);
  ExpectSamePoses(saved.value(), got, 1e-9);

  // Restarted, the node republishes it; a participant that joins afterwards gets it (transient
  // local) and nothing newer.
  StopNode();
  StartNode();
  ASSERT_TRUE(WaitUntil([&] { return Figure("calibration_version") == 1; }, 10s)) << message_;
  EXPECT_EQ(Value("state"), "monitoring");
  EXPECT_EQ(Value("state_file_problem"), "");
  dds::Participant late(domain_, "calib_node_test_late");
  std::mutex late_mutex;
  std::vector<asparagus_msgs::msg::RigCalibration> late_received;
  dds::Reader<topics::Calibration> late_reader(late, [&](const auto& m, const auto&) {
    std::lock_guard<std::mutex> lock(late_mutex);
    late_received.push_back(m);
  });
  ASSERT_TRUE(WaitUntil([&] {
    std::lock_guard<std::mutex> lock(late_mutex);
    return !late_received.empty();
  }, 10s)) << "the late joiner got no calibration";
  std::lock_guard<std::mutex> lock(late_mutex);
  ASSERT_EQ(late_received.size(), 1u);
  EXPECT_EQ(late_received[0].version(), 1u);
  ExpectSamePoses(ToLibraryCalibration(late_received[0]), got, 1e-9);
}

TEST_F(CalibNodeTest, SilentCameraGivesNoVersionAndAReasonMalformedFeaturesAreCounted) {
  LabFeatures();  // rendered before the node starts, so its waits are not spent rendering
  StartNode();
  const double probes = Figure("features_dropped");
  // Malformed messages: a descriptor length mismatch, an unknown camera, a NaN keypoint.
  const CameraFeatures& f = LabFeatures().instants[0].cameras[0];
  auto short_descriptors = ToMsg(f);
  short_descriptors.descriptors().resize(short_descriptors.descriptors().size() - 5);
  auto unknown = ToMsg(f);
  unknown.camera_id("cam9");
  auto nan = ToMsg(f);
  nan.keypoints()[3].x_px(std::nanf(""));
  for (const auto* m : {&short_descriptors, &unknown, &nan}) ASSERT_TRUE(writers_[0]->Write(*m));
  ASSERT_TRUE(WaitUntil([&] { return Figure("features_dropped") >= probes + 3; }, 10s));
  EXPECT_EQ(Figure("features_dropped"), probes + 3);
  EXPECT_NE(Value("last_dropped_reason").find("keypoint 3"), std::string::npos) << Value("last_dropped_reason");

  SendSequence({"cam2"});
  ASSERT_TRUE(WaitUntil([&] { return Figure("rejections") >= 1; }, 30s)) << message_;
  EXPECT_EQ(Value("last_rejection"), "camera 'cam2' sent no features in 8 instants; calibration kept");
  EXPECT_NE(message_.find("camera 'cam2' sent no features"), std::string::npos) << message_;
  EXPECT_EQ(Figure("calibration_version"), 0);
  EXPECT_EQ(Figure("accepted"), 0);
  // Every instant was released after its bounded wait, without cam2.
  EXPECT_EQ(Figure("instants_incomplete"), kInstants);
  EXPECT_EQ(Received(), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir_.path() + "/state/calibration.pbtxt"));
  // The node lives on.
  EXPECT_TRUE(node_->Running());
}

TEST_F(CalibNodeTest, BadStateFileIsReportedAndIgnored) {
  std::filesystem::create_directories(dir_.path() + "/state");
  dir_.Write("state/calibration.pbtxt", "version: 3 camera { camera_id: \"cam7\" }");
  StartNode();
  ASSERT_TRUE(WaitUntil([&] { return !Value("state_file_problem").empty(); }, 10s));
  EXPECT_NE(Value("state_file_problem").find("calibration.pbtxt"), std::string::npos) << Value("state_file_problem");
  EXPECT_EQ(Figure("calibration_version"), 0);
  EXPECT_EQ(Value("state"), "calibrating");
  EXPECT_EQ(Received(), 0u);
}

TEST_F(CalibNodeTest, AFullDiskIsReportedAndTheLastGoodStateKept) {
  LabFeatures();
  // The last good state: version 1 (the start rig's poses); its next version's temporary file on
  // a device that is always full.
  calib::Calibration last_good = calib::NominalCalibration(StartRig());
  last_good.version = 1;
  std::filesystem::create_directories(dir_.path() + "/state");
  const std::string state = dir_.Write("state/calibration.pbtxt", calib::SaveCalibration(last_good));
  std::filesystem::create_symlink("/dev/full", state + ".tmp");
  StartNode();
  ASSERT_TRUE(AwaitVersion(1, 10s).has_value()) << "the persisted calibration was not republished";
  SendSequence();
  ASSERT_TRUE(AwaitVersion(2, 60s).has_value()) << message_ << "; last result " << Value("last_result");
  ASSERT_TRUE(WaitUntil([&] { return !Value("persist_problem").empty(); }, 5s));
  EXPECT_EQ(Value("persist_problem"), state + ".tmp: No space left on device");
  EXPECT_NE(message_.find("not persisted: " + state + ".tmp: No space left on device"), std::string::npos) << message_;
  EXPECT_EQ(Figure("calibration_version"), 2);
  // The state file still holds version 1, whole.
  std::stringstream text;
  text << std::ifstream(state).rdbuf();
  const calib::Result<calib::Calibration> kept = calib::LoadCalibration(text.str(), state, StartRig());
  ASSERT_TRUE(kept.ok()) << kept.reason();
  EXPECT_EQ(kept.value().version, 1u);
  EXPECT_TRUE(node_->Running());
}

TEST_F(CalibNodeTest, BadConfigExitsWithCode2) {
  config::CalibNodeConfig bad = config_;
  bad.set_solve_rate_hz(0);
  bad.mutable_solve()->set_scale_camera_b("cam7");
  const std::string path = dir_.Write("bad.pbtxt", Text(bad));
  ChildProcess node({CALIB_NODE_BINARY, path}, dir_.path() + "/bad_log");
  int status = 0;
  ASSERT_TRUE(WaitUntil([&] { return !node.Running(&status); }, 10s));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::stringstream log;
  log << std::ifstream(dir_.path() + "/bad_log").rdbuf();
  EXPECT_NE(log.str().find("solve_rate_hz"), std::string::npos) << log.str();

  // A solve option that contradicts the rig is a config error too.
  bad.set_solve_rate_hz(1);
  const std::string path2 = dir_.Write("bad2.pbtxt", Text(bad));
  ChildProcess node2({CALIB_NODE_BINARY, path2}, dir_.path() + "/bad2_log");
  ASSERT_TRUE(WaitUntil([&] { return !node2.Running(&status); }, 10s));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::stringstream log2;
  log2 << std::ifstream(dir_.path() + "/bad2_log").rdbuf();
  EXPECT_NE(log2.str().find("cam7"), std::string::npos) << log2.str();
}

}  // namespace
}  // namespace asparagus
