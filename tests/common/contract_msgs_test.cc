// Each contract through its converter to its message and back: every field comes out as it went in.
#include "common/contract_msgs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

namespace asparagus {
namespace {

TEST(ContractMsgsTest, GroundTileRoundTripsEveryField) {
  GroundTile t;
  t.camera_id = "cam2";
  t.trigger_stamp_ns = 1'700'000'000'123'456'789;
  t.frame_index = 42;
  t.calibration_version = 3;
  t.grid = {-0.53, -0.41, 0.001, 7, 5};
  t.camera_position_rig = {0.1, -0.45, 0.6};
  t.probability = cv::Mat(5, 7, CV_8UC1);
  for (int i = 0; i < 35; ++i) t.probability.data[i] = static_cast<uint8_t>(7 * i);
  t.footprint.spans = {{0, 1, 6}, {1, 0, 7}, {4, 2, 3}};
  t.working_threshold = 217;
  const asparagus_msgs::msg::GroundTile m = ToMsg(t);
  EXPECT_EQ(m.header().frame_id(), "rig");
  EXPECT_EQ(m.data().size(), 35u);
  const GroundTile back = FromMsg(m);
  EXPECT_EQ(back.camera_id, t.camera_id);
  EXPECT_EQ(back.trigger_stamp_ns, t.trigger_stamp_ns);
  EXPECT_EQ(back.frame_index, t.frame_index);
  EXPECT_EQ(back.calibration_version, t.calibration_version);
  EXPECT_EQ(back.grid.origin_x_m, t.grid.origin_x_m);
  EXPECT_EQ(back.grid.origin_y_m, t.grid.origin_y_m);
  EXPECT_EQ(back.grid.resolution_m_per_px, t.grid.resolution_m_per_px);
  EXPECT_EQ(back.grid.width_px, 7);
  EXPECT_EQ(back.grid.height_px, 5);
  EXPECT_EQ(back.camera_position_rig, t.camera_position_rig);
  ASSERT_EQ(back.probability.size(), cv::Size(7, 5));
  EXPECT_EQ(0, std::memcmp(back.probability.data, t.probability.data, 35));
  EXPECT_EQ(back.footprint.spans, t.footprint.spans);
  EXPECT_EQ(back.working_threshold, 217);
  // Data of another length than the region's: a 1 x length image, which the reader's checks refuse.
  asparagus_msgs::msg::GroundTile short_one = m;
  short_one.data().pop_back();
  EXPECT_EQ(FromMsg(short_one).probability.size(), cv::Size(34, 1));
}

TEST(ContractMsgsTest, HypothesisArrayRoundTripsEveryField) {
  HypothesisArray a;
  a.trigger_stamp_ns = 99;
  a.calibration_version = 2;
  a.camera_ids = {"cam0", "cam1"};
  a.ground_image_published = true;
  Hypothesis h;
  h.base_rig = {0.12, -0.03};
  h.base_covariance_m2 << 4e-6, 1e-7, 2e-7, 9e-6;
  h.stem_length_m = 0.231;
  h.stem_length_variance_m2 = 3e-5;
  h.stem_length_is_lower_bound = true;
  h.score = 0.4;
  h.camera_ids = {"cam1", "cam0"};
  a.hypotheses = {h, h};
  a.hypotheses[1].stem_length_m = 0.19;
  const HypothesisArray back = FromMsg(ToMsg(a));
  EXPECT_EQ(back.trigger_stamp_ns, 99);
  EXPECT_EQ(back.calibration_version, 2u);
  EXPECT_EQ(back.camera_ids, a.camera_ids);
  EXPECT_TRUE(back.ground_image_published);
  ASSERT_EQ(back.hypotheses.size(), 2u);
  const Hypothesis& b = back.hypotheses[0];
  EXPECT_EQ(b.base_rig, h.base_rig);
  EXPECT_EQ(b.base_covariance_m2, h.base_covariance_m2);
  EXPECT_EQ(b.stem_length_m, 0.231);
  EXPECT_EQ(b.stem_length_variance_m2, 3e-5);
  EXPECT_TRUE(b.stem_length_is_lower_bound);
  EXPECT_EQ(b.score, 0.4);
  EXPECT_EQ(b.camera_ids, h.camera_ids);
  EXPECT_EQ(back.hypotheses[1].stem_length_m, 0.19);
}

TEST(ContractMsgsTest, HarvestTargetRoundTripsEveryField) {
  HarvestTarget t;
  t.trigger_stamp_ns = 1234;
  t.track_id = 77;
  t.decision = Decision::kDiscard;
  t.cut_point_rig = {0.3, 0.1, 0.02};
  t.cut_point_field = {12.3, 0.1, 0.02};
  t.stem_length_m = 0.27;
  t.stem_length_sigma_m = 0.002;
  t.base_covariance_m2 << 1e-6, 0, 0, 2e-6;
  t.expected_at_cutter_ns = 5678;
  t.uncertain = true;
  t.reachable = false;
  const HarvestTarget back = FromMsg(ToMsg(t));
  EXPECT_EQ(back.trigger_stamp_ns, 1234);
  EXPECT_EQ(back.track_id, 77u);
  EXPECT_EQ(back.decision, Decision::kDiscard);
  EXPECT_EQ(back.cut_point_rig, t.cut_point_rig);
  EXPECT_EQ(back.cut_point_field, t.cut_point_field);
  EXPECT_EQ(back.stem_length_m, 0.27);
  EXPECT_EQ(back.stem_length_sigma_m, 0.002);
  EXPECT_EQ(back.base_covariance_m2, t.base_covariance_m2);
  EXPECT_EQ(back.expected_at_cutter_ns, std::optional<TimeNs>(5678));
  EXPECT_TRUE(back.uncertain);
  EXPECT_FALSE(back.reachable);
  t.expected_at_cutter_ns.reset();  // none: the message says 0
  EXPECT_FALSE(FromMsg(ToMsg(t)).expected_at_cutter_ns.has_value());
}

TEST(ContractMsgsTest, TrackArrayRoundTripsEveryField) {
  TrackArray a;
  a.trigger_stamp_ns = 4321;
  a.T_field_rig.translation() << 3.5, 0.01, 0;
  Track t;
  t.id = 5;
  t.state = TrackState::kDecided;
  t.base_field = {3.7, 0.02};
  t.base_rig = {0.2, 0.01};
  t.base_covariance_m2 << 1e-6, 1e-8, 1e-8, 3e-6;
  t.stem_length_m = 0.22;
  t.stem_length_variance_m2 = 4e-6;
  t.associated_frames = 12;
  t.missed_frames = 2;
  t.decision = Decision::kHarvest;
  a.tracks = {t};
  const asparagus_msgs::msg::TrackArray m = ToMsg(a);
  EXPECT_EQ(m.header().frame_id(), "field");
  const TrackArray back = FromMsg(m);
  EXPECT_EQ(back.trigger_stamp_ns, 4321);
  EXPECT_TRUE(back.T_field_rig.isApprox(a.T_field_rig));
  ASSERT_EQ(back.tracks.size(), 1u);
  const Track& b = back.tracks[0];
  EXPECT_EQ(b.id, 5u);
  EXPECT_EQ(b.state, TrackState::kDecided);
  EXPECT_EQ(b.base_field, t.base_field);
  EXPECT_EQ(b.base_rig, t.base_rig);
  EXPECT_EQ(b.base_covariance_m2, t.base_covariance_m2);
  EXPECT_EQ(b.stem_length_m, 0.22);
  EXPECT_EQ(b.stem_length_variance_m2, 4e-6);
  EXPECT_EQ(b.associated_frames, 12);
  EXPECT_EQ(b.missed_frames, 2);
  EXPECT_EQ(b.decision, Decision::kHarvest);
}

TEST(ContractMsgsTest, OdometryRoundTripsEveryField) {
  Odometry o;
  o.stamp_ns = 1'700'000'000'005'000'000;
  o.velocity_rig_m_s = {0.52, -0.013};
  o.velocity_covariance_m2_s2 << 1e-4, 2e-6, 3e-6, 4e-4;
  o.yaw_rate_rad_s = 0.021;
  o.yaw_rate_variance_rad2_s2 = 5e-5;
  const geometry_msgs::msg::TwistWithCovarianceStamped m = ToMsg(o);
  EXPECT_EQ(m.header().frame_id(), "rig");
  // ROS 2's layout: row-major 6x6 over x, y, z and the rotations about x, y, z.
  EXPECT_EQ(m.twist().covariance()[1], 2e-6);
  EXPECT_EQ(m.twist().covariance()[6], 3e-6);
  EXPECT_EQ(m.twist().covariance()[35], 5e-5);
  // What a rig on the ground does not measure: 0, with a variance no filter trusts.
  EXPECT_EQ(m.twist().twist().linear().z(), 0);
  EXPECT_EQ(m.twist().twist().angular().x(), 0);
  EXPECT_EQ(m.twist().covariance()[14], 1e6);
  EXPECT_EQ(m.twist().covariance()[21], 1e6);
  EXPECT_EQ(m.twist().covariance()[28], 1e6);
  EXPECT_EQ(m.twist().covariance()[2], 0);
  const Odometry back = FromMsg(m);
  EXPECT_EQ(back.stamp_ns, o.stamp_ns);
  EXPECT_EQ(back.velocity_rig_m_s, o.velocity_rig_m_s);
  EXPECT_EQ(back.velocity_covariance_m2_s2, o.velocity_covariance_m2_s2);
  EXPECT_EQ(back.yaw_rate_rad_s, 0.021);
  EXPECT_EQ(back.yaw_rate_variance_rad2_s2, 5e-5);
}

// A 7 x 5 region at 1 mm, and an image of it whose pixels are 7 * index.
GroundGrid Region() { return {-0.53, -0.41, 0.001, 7, 5}; }

GroundImage Image() {
  GroundImage g;
  g.grid = Region();
  g.trigger_stamp_ns = 1'700'000'000'018'000'000;
  g.image = cv::Mat(5, 7, CV_8UC1);
  for (int i = 0; i < 35; ++i) g.image.data[i] = static_cast<uint8_t>(7 * i);
  return g;
}

TEST(ContractMsgsTest, GroundImageRoundTripsIntoAKeptMessage) {
  sensor_msgs::msg::Image m;
  ToMsg(Image(), &m);
  EXPECT_EQ(m.header().frame_id(), "rig");
  EXPECT_EQ(m.encoding(), "mono8");
  EXPECT_EQ(m.width(), 7u);
  EXPECT_EQ(m.height(), 5u);
  EXPECT_EQ(m.step(), 7u);
  EXPECT_EQ(m.is_bigendian(), 0);
  const std::optional<GroundImage> back = FromMsg(m, Region());
  ASSERT_TRUE(back);
  EXPECT_EQ(back->trigger_stamp_ns, 1'700'000'000'018'000'000);
  EXPECT_EQ(back->grid.origin_x_m, -0.53);
  EXPECT_EQ(back->grid.width_px, 7);
  ASSERT_EQ(back->image.size(), cv::Size(7, 5));
  ASSERT_EQ(back->image.type(), CV_8UC1);
  EXPECT_EQ(0, std::memcmp(back->image.data, Image().image.data, 35));
  // The pixels are copied: the message's buffer may be reused.
  m.data()[0] = 99;
  EXPECT_EQ(back->image.at<uint8_t>(0, 0), 0);
  // The next image into the same message keeps its buffer.
  const uint8_t* buffer = m.data().data();
  GroundImage next = Image();
  next.image.setTo(3);
  ToMsg(next, &m);
  EXPECT_EQ(m.data().data(), buffer);
  EXPECT_EQ(m.data()[34], 3);
  // A view into a wider image (rows not contiguous) goes out unpadded.
  cv::Mat wide(5, 9, CV_8UC1, cv::Scalar(1));
  wide.colRange(0, 7).setTo(5);
  next.image = wide.colRange(0, 7);
  ToMsg(next, &m);
  EXPECT_EQ(m.step(), 7u);
  EXPECT_EQ(m.data().size(), 35u);
  EXPECT_EQ(std::count(m.data().begin(), m.data().end(), 5), 35);
  next.image = cv::Mat(5, 7, CV_8UC3);
  EXPECT_THROW(ToMsg(next, &m), std::invalid_argument);
}

TEST(ContractMsgsTest, GroundImageThatIsNotTheRegionsIsRefused) {
  sensor_msgs::msg::Image good;
  ToMsg(Image(), &good);
  sensor_msgs::msg::Image m = good;
  m.encoding("rgb8");
  EXPECT_FALSE(FromMsg(m, Region())) << "encoding";
  m = good;
  m.encoding("mono16");
  EXPECT_FALSE(FromMsg(m, Region())) << "encoding";
  GroundGrid wider = Region();
  wider.width_px = 8;
  EXPECT_FALSE(FromMsg(good, wider)) << "width";
  GroundGrid taller = Region();
  taller.height_px = 6;
  EXPECT_FALSE(FromMsg(good, taller)) << "height";
  m = good;  // padded rows: 8 bytes a row, 7 pixels
  m.step(8);
  m.data().resize(40);
  EXPECT_FALSE(FromMsg(m, Region())) << "step";
  m = good;
  m.data().pop_back();
  EXPECT_FALSE(FromMsg(m, Region())) << "data short";
  m = good;
  m.data().push_back(0);
  EXPECT_FALSE(FromMsg(m, Region())) << "data long";
  EXPECT_TRUE(FromMsg(good, Region()));
}

RigCalibration Calibration() {
  RigCalibration r;
  r.version = 6;
  r.stamp_ns = 1'700'000'000'000'000'000;
  r.apply_from_ns = 1'700'000'000'036'000'000;
  for (const char* id : {"cam0", "cam1"}) {
    CameraCalibration c;
    c.camera_id = id;
    c.model = {2048, 1536, 1400.5, 1401.25, 1020.75, 770.5, {-0.21, 0.07, 0.0008, -0.0005, 0.01}};
    c.T_rig_cam = Pose3(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.6, 0.8, 0)));
    c.T_rig_cam.translation() << 0.12, -0.3, 0.61;
    c.calibration_version = 6;
    c.reprojection_rms_px = 0.31;
    r.cameras.push_back(c);
  }
  r.cameras[1].model.fx_px = 1399;
  r.ground_plane_rig = {0.001, -0.002, 0.0004, 0.0006, 4800};
  r.reprojection_rms_px = 0.29;
  return r;
}

TEST(ContractMsgsTest, RigCalibrationRoundTripsEveryField) {
  const RigCalibration r = Calibration();
  const asparagus_msgs::msg::RigCalibration m = ToMsg(r);
  EXPECT_EQ(m.header().frame_id(), "rig");
  EXPECT_EQ(m.ground_plane().frame_id(), "rig");
  const RigCalibration back = FromMsg(m);
  EXPECT_EQ(back.version, 6u);
  EXPECT_EQ(back.stamp_ns, r.stamp_ns);
  EXPECT_EQ(back.apply_from_ns, r.apply_from_ns);
  ASSERT_EQ(back.cameras.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const CameraCalibration& a = r.cameras[i];
    const CameraCalibration& b = back.cameras[i];
    EXPECT_EQ(b.camera_id, a.camera_id);
    EXPECT_EQ(b.model.width_px, 2048);
    EXPECT_EQ(b.model.height_px, 1536);
    EXPECT_EQ(b.model.fx_px, a.model.fx_px);
    EXPECT_EQ(b.model.fy_px, 1401.25);
    EXPECT_EQ(b.model.cx_px, 1020.75);
    EXPECT_EQ(b.model.cy_px, 770.5);
    EXPECT_EQ(b.model.distortion, a.model.distortion);
    EXPECT_TRUE(b.T_rig_cam.isApprox(a.T_rig_cam, 1e-15));
    EXPECT_EQ(b.calibration_version, 6u);
    EXPECT_EQ(b.reprojection_rms_px, 0.31);
  }
  EXPECT_EQ(back.cameras[1].model.fx_px, 1399);
  EXPECT_EQ(back.ground_plane_rig.a, 0.001);
  EXPECT_EQ(back.ground_plane_rig.b, -0.002);
  EXPECT_EQ(back.ground_plane_rig.c_m, 0.0004);
  EXPECT_EQ(back.ground_plane_rig.residual_rms_m, 0.0006);
  EXPECT_EQ(back.ground_plane_rig.points_used, 4800u);
  EXPECT_EQ(back.reprojection_rms_px, 0.29);
  ASSERT_NE(back.Find("cam1"), nullptr);
  EXPECT_EQ(back.Find("cam1")->model.fx_px, 1399);
}

TEST(ContractMsgsTest, RigCalibrationWithoutTheCameraGivesNoneForIt) {
  const RigCalibration back = FromMsg(ToMsg(Calibration()));
  EXPECT_EQ(back.Find("cam2"), nullptr);
  EXPECT_EQ(FromMsg(asparagus_msgs::msg::RigCalibration()).Find("cam0"), nullptr) << "no camera at all";
}

// Each bad camera value: the whole calibration is refused, naming the camera.
TEST(ContractMsgsTest, RigCalibrationWithABadCameraIsRefusedNamingIt) {
  const asparagus_msgs::msg::RigCalibration good = ToMsg(Calibration());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<const char*, std::function<void(asparagus_msgs::msg::CameraCalibration&)>>> bad = {
      {"bad focal length or size", [](auto& c) { c.fx_px(0); }},
      {"bad focal length or size", [](auto& c) { c.fy_px(-1400); }},
      {"bad focal length or size", [&](auto& c) { c.fx_px(nan); }},
      {"bad focal length or size", [&](auto& c) { c.cy_px(nan); }},
      {"bad focal length or size", [](auto& c) { c.width_px(0); }},
      {"bad focal length or size", [](auto& c) { c.height_px(0); }},
      {"non-finite distortion", [](auto& c) { c.distortion()[4] = std::numeric_limits<double>::infinity(); }},
  };
  for (const auto& [reason, spoil] : bad) {
    asparagus_msgs::msg::RigCalibration m = good;
    spoil(m.cameras()[1]);
    try {
      FromMsg(m);
      ADD_FAILURE() << "accepted: " << reason;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), std::string("calibration of camera 'cam1' has a ") + reason);
    }
  }
}

}  // namespace
}  // namespace asparagus
