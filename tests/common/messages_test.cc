// Every message type of the contract, filled in every field, goes through real Fast DDS
// participants (two per test, with the QoS profiles of deploy/dds/) and must arrive unchanged.
#include <gtest/gtest.h>

#include <algorithm>

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "common/dds.h"
#include "common/diagnostics.h"
#include "common/msg_conversions.h"
#include "common/raw_dds.h"
#include "common/topics.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;
using testing::Latch;
using testing::LoadSourceProfiles;
using testing::TestDomainId;
using testing::WaitUntil;

std_msgs::msg::Header MakeHeader(int32_t sec, const std::string& frame) {
  std_msgs::msg::Header h;
  h.stamp().sec(sec);
  h.stamp().nanosec(123456789);
  h.frame_id(frame);
  return h;
}

geometry_msgs::msg::Point MakePoint(double x, double y, double z) {
  geometry_msgs::msg::Point p;
  p.x(x);
  p.y(y);
  p.z(z);
  return p;
}

geometry_msgs::msg::Pose MakePose(double k) {
  geometry_msgs::msg::Pose p;
  p.position(MakePoint(k, k + 1, k + 2));
  p.orientation().x(0.1 * k);
  p.orientation().y(0.2 * k);
  p.orientation().z(0.3 * k);
  p.orientation().w(0.4 * k);
  return p;
}

// Publishes `sent` from one participant and returns what a second participant receives.
template <class TopicT>
typename TopicT::PubSubType::type RoundTrip(const typename TopicT::PubSubType::type& sent) {
  using Sample = typename TopicT::PubSubType::type;
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant publisher(domain, "test_publisher");
  dds::Participant subscriber(domain, "test_subscriber");
  Latch<Sample> got;
  dds::Reader<TopicT> reader(subscriber, [&](const Sample& s, const auto&) { got.Set(s); });
  dds::Writer<TopicT> writer(publisher);
  EXPECT_TRUE(WaitUntil([&] { return writer.MatchedReaders() > 0 && reader.MatchedWriters() > 0; }, 10s))
      << TopicT::kName << ": writer and reader did not match";
  Sample received;
  // Best-effort topics may drop a sample; resend until one arrives or the deadline passes.
  bool arrived = false;
  for (int attempt = 0; attempt < 100 && !arrived; ++attempt) {
    EXPECT_TRUE(writer.Write(sent));
    arrived = got.WaitFor(100ms, &received);
  }
  EXPECT_TRUE(arrived) << TopicT::kName << ": nothing received";
  return received;
}

TEST(MessagesTest, GroundTileArrivesWithEveryField) {
  asparagus_msgs::msg::GroundTile tile;
  tile.header(MakeHeader(1700000000, "rig"));
  tile.camera_id("cam1");
  tile.frame_index(4242);
  tile.calibration_version(7);
  tile.region().origin_x_m(-0.5);
  tile.region().origin_y_m(-0.4);
  tile.region().resolution_m_per_px(0.001);
  tile.region().width_px(1000);
  tile.region().height_px(800);
  tile.camera_position_rig(MakePoint(-0.3, 0.25, 0.62));
  tile.data().resize(1000 * 800);
  for (size_t i = 0; i < tile.data().size(); ++i) tile.data()[i] = static_cast<uint8_t>(i * 31 % 251);
  tile.seen().resize(2);
  tile.seen()[0].v(3);
  tile.seen()[0].begin(10);
  tile.seen()[0].end(400);
  tile.seen()[1].v(3);
  tile.seen()[1].begin(600);
  tile.seen()[1].end(1000);

  const auto got = RoundTrip<topics::GroundTiles>(tile);
  EXPECT_EQ(got.camera_id(), "cam1");
  EXPECT_EQ(got.frame_index(), 4242u);
  EXPECT_EQ(got.region().width_px(), 1000u);
  EXPECT_DOUBLE_EQ(got.camera_position_rig().z(), 0.62);
  ASSERT_EQ(got.data().size(), 800000u);
  EXPECT_EQ(got.data()[799999], static_cast<uint8_t>(799999ull * 31 % 251));
  ASSERT_EQ(got.seen().size(), 2u);
  EXPECT_EQ(got.seen()[1].begin(), 600);
  EXPECT_EQ(got.seen()[1].end(), 1000);
  EXPECT_TRUE(got == tile);
}

TEST(MessagesTest, GroundImageArrivesWithEveryField) {
  sensor_msgs::msg::Image image;
  image.header(MakeHeader(5, "rig"));
  image.height(80);
  image.width(100);
  image.encoding("mono8");
  image.is_bigendian(1);
  image.step(100);
  image.data().assign(8000, 0);
  for (size_t i = 0; i < image.data().size(); ++i) image.data()[i] = static_cast<uint8_t>(i % 255);

  const auto got = RoundTrip<topics::GroundImage>(image);
  EXPECT_EQ(got.encoding(), "mono8");
  EXPECT_EQ(got.step(), 100u);
  EXPECT_TRUE(got == image);
}

TEST(MessagesTest, HypothesesArriveWithEveryField) {
  asparagus_msgs::msg::HypothesisArray array;
  array.header(MakeHeader(10, "rig"));
  array.calibration_version(3);
  array.camera_ids({"cam0", "cam1"});
  for (int i = 0; i < 3; ++i) {
    asparagus_msgs::msg::Hypothesis h;
    h.base_rig(MakePoint(0.01 * i, -0.02 * i, 0));
    h.base_covariance({1e-6 * (i + 1), 2e-7, 2e-7, 3e-6});
    h.stem_length_m(0.21 + 0.01 * i);
    h.stem_length_variance_m2(4e-5);
    h.stem_length_is_lower_bound(i == 1);
    h.score(0.3 + i);
    h.camera_ids({"cam0", "cam2"});
    array.hypotheses().push_back(h);
  }
  const auto got = RoundTrip<topics::Hypotheses>(array);
  ASSERT_EQ(got.hypotheses().size(), 3u);
  EXPECT_DOUBLE_EQ(got.hypotheses()[2].stem_length_m(), 0.23);
  EXPECT_TRUE(got.hypotheses()[1].stem_length_is_lower_bound());
  EXPECT_FALSE(got.hypotheses()[2].stem_length_is_lower_bound());
  EXPECT_DOUBLE_EQ(got.hypotheses()[1].base_covariance()[3], 3e-6);
  EXPECT_TRUE(got == array);
}

TEST(MessagesTest, TracksArriveWithEveryField) {
  asparagus_msgs::msg::TrackArray array;
  array.header(MakeHeader(11, "field"));
  array.T_field_rig(MakePose(2));
  asparagus_msgs::msg::Track t;
  t.id(99);
  t.state(asparagus_msgs::msg::Track_Constants::CONFIRMED);
  t.base_field(MakePoint(3.1, 0.2, 0));
  t.base_rig(MakePoint(0.1, 0.2, 0));
  t.base_covariance({1, 2, 3, 4});
  t.stem_length_m(0.24);
  t.stem_length_variance_m2(1e-5);
  t.associated_frames(12);
  t.missed_frames(2);
  t.decision(asparagus_msgs::msg::HarvestTarget_Constants::HARVEST);
  array.tracks().push_back(t);

  const auto got = RoundTrip<topics::Tracks>(array);
  ASSERT_EQ(got.tracks().size(), 1u);
  EXPECT_EQ(got.tracks()[0].id(), 99u);
  EXPECT_EQ(got.tracks()[0].missed_frames(), 2u);
  EXPECT_TRUE(got == array);
}

TEST(MessagesTest, HarvestTargetArrivesWithEveryField) {
  asparagus_msgs::msg::HarvestTarget target;
  target.header(MakeHeader(12, "rig"));
  target.track_id(77);
  target.decision(asparagus_msgs::msg::HarvestTarget_Constants::DISCARD);
  target.cut_point_rig(MakePoint(-0.2, 0.05, 0.02));
  target.cut_point_field(MakePoint(5.3, 0.05, 0.02));
  target.stem_length_m(0.27);
  target.stem_length_sigma_m(0.003);
  target.base_covariance({1e-6, 0, 0, 1e-6});
  target.expected_at_cutter(ToMsgTime(FromSeconds(12.5)));
  target.uncertain(true);
  target.reachable(true);

  const auto got = RoundTrip<topics::HarvestTargets>(target);
  EXPECT_EQ(got.decision(), asparagus_msgs::msg::HarvestTarget_Constants::DISCARD);
  EXPECT_EQ(FromMsgTime(got.expected_at_cutter()), FromSeconds(12.5));
  EXPECT_TRUE(got.uncertain());
  EXPECT_TRUE(got == target);
}

asparagus_msgs::msg::RigCalibration MakeCalibration(uint32_t version) {
  asparagus_msgs::msg::RigCalibration calib;
  calib.header(MakeHeader(13, "rig"));
  calib.version(version);
  for (int i = 0; i < 3; ++i) {
    asparagus_msgs::msg::CameraCalibration c;
    c.camera_id("cam" + std::to_string(i));
    c.width_px(2048);
    c.height_px(1536);
    c.fx_px(1800 + i);
    c.fy_px(1801 + i);
    c.cx_px(1024.5);
    c.cy_px(768.25);
    c.distortion({-0.1, 0.02, 0.001, -0.002, 0.0005});
    c.T_rig_cam(MakePose(i + 1));
    c.reprojection_rms_px(0.3 + i);
    calib.cameras().push_back(c);
  }
  calib.ground_plane().frame_id("cam0");
  calib.ground_plane().a(0.01);
  calib.ground_plane().b(-0.02);
  calib.ground_plane().c(0.61);
  calib.ground_plane().residual_rms_m(0.0004);
  calib.ground_plane().points_used(1234);
  calib.reprojection_rms_px(0.41);
  return calib;
}

TEST(MessagesTest, CalibrationArrivesWithEveryField) {
  const auto calib = MakeCalibration(5);
  const auto got = RoundTrip<topics::Calibration>(calib);
  ASSERT_EQ(got.cameras().size(), 3u);
  EXPECT_DOUBLE_EQ(got.cameras()[2].fx_px(), 1802);
  EXPECT_EQ(got.ground_plane().points_used(), 1234u);
  EXPECT_TRUE(got == calib);
}

TEST(MessagesTest, CalibFeaturesArriveWithEveryField) {
  asparagus_msgs::msg::CalibFeatures features;
  features.header(MakeHeader(14, "cam1"));
  features.camera_id("cam1");
  features.image_width_px(2048);
  features.image_height_px(1536);
  for (int i = 0; i < 50; ++i) {
    asparagus_msgs::msg::Keypoint k;
    k.x_px(10.5f + i);
    k.y_px(20.25f + i);
    k.size_px(31);
    k.angle_rad(0.5f);
    k.response(0.001f * i);
    features.keypoints().push_back(k);
  }
  features.descriptor_type("orb");
  features.descriptor_bytes(32);
  features.descriptors().assign(50 * 32, 0);
  for (size_t i = 0; i < features.descriptors().size(); ++i) features.descriptors()[i] = static_cast<uint8_t>(i);

  const auto got = RoundTrip<topics::CalibFeatures>(features);
  ASSERT_EQ(got.keypoints().size(), 50u);
  EXPECT_FLOAT_EQ(got.keypoints()[49].x_px(), 59.5f);
  EXPECT_EQ(got.descriptors().size(), 1600u);
  EXPECT_TRUE(got == features);
}

TEST(MessagesTest, OdometryArrivesWithEveryField) {
  geometry_msgs::msg::TwistWithCovarianceStamped odom;
  odom.header(MakeHeader(15, "rig"));
  odom.twist().twist().linear().x(1.5);
  odom.twist().twist().linear().y(0.01);
  odom.twist().twist().linear().z(-0.02);
  odom.twist().twist().angular().x(0.001);
  odom.twist().twist().angular().y(0.002);
  odom.twist().twist().angular().z(0.003);
  for (int i = 0; i < 36; ++i) odom.twist().covariance()[i] = 0.01 * i;

  const auto got = RoundTrip<topics::Odometry>(odom);
  EXPECT_DOUBLE_EQ(got.twist().twist().linear().x(), 1.5);
  EXPECT_DOUBLE_EQ(got.twist().covariance()[35], 0.35);
  EXPECT_TRUE(got == odom);
}

TEST(MessagesTest, DiagnosticsArriveWithEveryField) {
  diagnostic_msgs::msg::DiagnosticArray array;
  array.header(MakeHeader(16, ""));
  diagnostic_msgs::msg::DiagnosticStatus status;
  status.level(diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN);
  status.name("camera_node/cam1");
  status.message("degraded: 2 dropped frames");
  status.hardware_id("SIM-CAM-1");
  diagnostic_msgs::msg::KeyValue kv;
  kv.key("frame_rate_hz");
  kv.value("54.9");
  status.values().push_back(kv);
  array.status().push_back(status);

  const auto got = RoundTrip<topics::Diagnostics>(array);
  ASSERT_EQ(got.status().size(), 1u);
  EXPECT_EQ(got.status()[0].values()[0].value(), "54.9");
  EXPECT_TRUE(got == array);
}

// A window of samples goes into a report as its median, 99th percentile and maximum.
TEST(MessagesTest, DiagnosticValuesOfAWindowOfSamples) {
  RecentPercentiles step_ms(100);
  for (int i = 1; i <= 100; ++i) step_ms.Add(i);
  dds::DiagnosticValues v;
  v.Add("step_ms", step_ms);
  ASSERT_EQ(v.values().size(), 3u);
  EXPECT_EQ(v.values()[0].first, "step_ms_p50");
  EXPECT_DOUBLE_EQ(std::stod(v.values()[0].second), 50);
  EXPECT_EQ(v.values()[1].first, "step_ms_p99");
  EXPECT_DOUBLE_EQ(std::stod(v.values()[1].second), 99);
  EXPECT_EQ(v.values()[2].first, "step_ms_max");
  EXPECT_DOUBLE_EQ(std::stod(v.values()[2].second), 100);
}

// Every report carries the process's CPU time (cpu_s), growing with the work done between reports.
// Each report is published again until it arrives: the reader may have matched the writer before
// the writer has matched it (a lost first report failed this test on a loaded machine).
TEST(MessagesTest, EveryDiagnosticsReportCarriesTheProcessCpu) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant participant(domain, "diagnostics_cpu");
  std::mutex mutex;
  std::map<std::string, double> cpu_s;  // of the last report received with each message
  dds::Reader<topics::Diagnostics> reader(participant, [&](const auto& array, const auto&) {
    const auto& status = array.status().at(0);
    ASSERT_FALSE(status.values().empty());
    EXPECT_EQ(status.values().back().key(), "cpu_s");
    std::lock_guard<std::mutex> lock(mutex);
    cpu_s[status.message()] = std::stod(status.values().back().value());
  });
  dds::DiagnosticsPublisher publisher(participant, "test_node", "");
  ASSERT_TRUE(WaitUntil([&] { return reader.MatchedWriters() > 0; }, 10s));
  auto publish_until_received = [&](const std::string& message) {
    return WaitUntil(
        [&] {
          publisher.Publish(WallClockNow(), dds::Health::kOk, message, dds::DiagnosticValues().Add("k", int64_t{1}));
          std::lock_guard<std::mutex> lock(mutex);
          return cpu_s.count(message) > 0;
        },
        10s, std::chrono::milliseconds(100));
  };
  ASSERT_TRUE(publish_until_received("first"));
  double first = 0;
  {
    std::lock_guard<std::mutex> lock(mutex);
    first = cpu_s.at("first");
  }
  const TimeNs burn_until_cpu = ProcessCpuNow() + FromSeconds(0.2);
  volatile double x = 0;
  while (ProcessCpuNow() < burn_until_cpu) x = x + 1;
  ASSERT_TRUE(publish_until_received("second"));
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_GT(first, 0);
  EXPECT_GE(cpu_s.at("second") - first, 0.2);
  EXPECT_LT(cpu_s.at("second") - first, 5.0);
}

// A step of the wall clock between two reports (the stamp is the wall clock) turns the second into
// a warning that names it, with the step among the figures; cpu_s stays last.
TEST(MessagesTest, AWallClockStepMakesTheNextReportAWarningNamingIt) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant participant(domain, "diagnostics_clock");
  std::mutex mutex;
  std::vector<diagnostic_msgs::msg::DiagnosticStatus> got;
  dds::Reader<topics::Diagnostics> reader(participant, [&](const auto& array, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    got.push_back(array.status().at(0));
  });
  dds::DiagnosticsPublisher publisher(participant, "test_node", "");
  ASSERT_TRUE(WaitUntil([&] { return reader.MatchedWriters() > 0; }, 10s));
  publisher.Publish(WallClockNow(), dds::Health::kOk, "tracking", dds::DiagnosticValues());
  publisher.Publish(WallClockNow() + FromSeconds(3600), dds::Health::kOk, "tracking", dds::DiagnosticValues());
  ASSERT_TRUE(WaitUntil([&] { std::lock_guard<std::mutex> lock(mutex); return got.size() == 2; }, 10s));
  std::lock_guard<std::mutex> lock(mutex);
  auto value = [](const diagnostic_msgs::msg::DiagnosticStatus& s, const std::string& key) {
    for (const auto& kv : s.values()) if (kv.key() == key) return kv.value();
    return std::string("absent");
  };
  EXPECT_EQ(got[0].level(), static_cast<uint8_t>(dds::Health::kOk));
  EXPECT_EQ(got[0].message(), "tracking");
  EXPECT_EQ(value(got[0], "wall_clock_jumps"), "0");
  EXPECT_EQ(got[1].level(), static_cast<uint8_t>(dds::Health::kWarn));
  EXPECT_EQ(got[1].message().rfind("tracking; the wall clock jumped by +3600.0", 0), 0u) << got[1].message();
  EXPECT_EQ(value(got[1], "wall_clock_jumps"), "1");
  EXPECT_NEAR(std::stod(value(got[1], "wall_clock_last_jump_s")), 3600, 0.5);
  EXPECT_EQ(got[1].values().back().key(), "cpu_s");
}

// The calibration is transient local: a reader that joins after the write still gets the last one.
TEST(MessagesTest, LateJoinerGetsTheCurrentCalibration) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant publisher(domain, "calib");
  dds::Writer<topics::Calibration> writer(publisher);
  ASSERT_TRUE(writer.Write(MakeCalibration(1)));
  ASSERT_TRUE(writer.Write(MakeCalibration(2)));

  dds::Participant late(domain, "late_joiner");
  Latch<uint32_t> version;
  int samples = 0;
  dds::Reader<topics::Calibration> reader(late, [&](const auto& c, const auto&) {
    ++samples;
    version.Set(c.version());
  });
  uint32_t got = 0;
  ASSERT_TRUE(version.WaitFor(10s, &got));
  // Keep last 1: only the newest version is kept for late joiners.
  EXPECT_EQ(got, 2u);
  EXPECT_EQ(samples, 1);
}

// A restarted tracker_node (topics::HypothesesForTracker) receives the instants fusion published
// while it was down from the writer's history; every other reader (best effort, volatile) gets
// only what is published after it joined. Fast DDS 2.9 sends no history to a best-effort reader
// either, even one that asks for transient-local durability: only a reliable reader gets it.
TEST(MessagesTest, ALateTrackerGetsTheHypothesesHistoryOtherReadersDoNot) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant publisher(domain, "fusion");
  dds::Writer<topics::Hypotheses> writer(publisher);
  auto sample = [](int32_t sec) {
    asparagus_msgs::msg::HypothesisArray h;
    h.header(MakeHeader(sec, "rig"));
    return h;
  };
  for (int32_t k = 1; k <= 5; ++k) ASSERT_TRUE(writer.Write(sample(k)));

  dds::Participant late(domain, "late");
  std::mutex mutex;
  std::vector<int32_t> tracker_got, viewer_got;
  dds::Reader<topics::HypothesesForTracker> tracker(late, [&](const auto& m, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    tracker_got.push_back(m.header().stamp().sec());
  });
  dds::Reader<topics::Hypotheses> viewer(late, [&](const auto& m, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    viewer_got.push_back(m.header().stamp().sec());
  });
  namespace fdds = eprosima::fastdds::dds;
  fdds::DataReaderQos qos;
  ASSERT_EQ(late.subscriber()->get_datareader_qos_from_profile("hypotheses_tracker", qos), ReturnCode_t::RETCODE_OK);
  qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  fdds::DataReader* best_effort = late.subscriber()->create_datareader(
      late.GetTopic(topics::Hypotheses::kName,
                    fdds::TypeSupport(new dds::CheckedPubSubType<topics::Hypotheses::PubSubType>())),
      qos);
  ASSERT_NE(best_effort, nullptr);
  // Matching is seen at either end at its own time: a best-effort reader gets what is written once
  // both ends have matched.
  ASSERT_TRUE(WaitUntil(
      [&] {
        fdds::SubscriptionMatchedStatus status;
        best_effort->get_subscription_matched_status(status);
        return writer.MatchedReaders() == 3 && tracker.MatchedWriters() == 1 && viewer.MatchedWriters() == 1 &&
               status.current_count == 1;
      },
      10s));
  ASSERT_TRUE(writer.Write(sample(6)));
  std::vector<int32_t> best_effort_got;
  ASSERT_TRUE(WaitUntil(
      [&] {
        asparagus_msgs::msg::HypothesisArray m;
        fdds::SampleInfo info;
        while (best_effort->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
          if (info.valid_data) best_effort_got.push_back(m.header().stamp().sec());
        }
        std::lock_guard<std::mutex> lock(mutex);
        return tracker_got.size() == 6 && !viewer_got.empty() && !best_effort_got.empty() &&
               best_effort_got.back() == 6;
      },
      10s))
      << "tracker " << tracker_got.size() << ", viewer " << viewer_got.size() << ", best effort " << best_effort_got.size();
  late.subscriber()->delete_datareader(best_effort);
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(tracker_got, (std::vector<int32_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(viewer_got, (std::vector<int32_t>{6}));
  EXPECT_EQ(best_effort_got, (std::vector<int32_t>{6}));
}

// A fusion_node restarted in lockstep (topics::GroundTilesForFusion) receives each camera writer's
// last 8 tiles (topics::GroundTilesLockstep), two cameras' in one reader history; the realtime
// reader (topics::GroundTiles) gets only what is written after it joined.
TEST(MessagesTest, ARestartedLockstepFusionGetsTheCamerasLastTiles) {
  LoadSourceProfiles();
  const uint32_t domain = TestDomainId();
  dds::Participant cameras(domain, "cameras");
  dds::Writer<topics::GroundTiles> cam0(cameras, topics::GroundTilesLockstep::kProfile);
  dds::Writer<topics::GroundTiles> cam1(cameras, topics::GroundTilesLockstep::kProfile);
  auto tile = [](const std::string& camera, uint32_t frame) {
    asparagus_msgs::msg::GroundTile t;
    t.camera_id(camera);
    t.frame_index(frame);
    t.data().resize(300'000);  // a tile's size: many fragments
    return t;
  };
  // Each writer keeps its last 8: the first 2 are gone before the reader comes.
  constexpr uint32_t kKept = 8, kWritten = kKept + 2;
  for (uint32_t k = 1; k <= kWritten; ++k) {
    ASSERT_TRUE(cam0.Write(tile("cam0", k)));
    ASSERT_TRUE(cam1.Write(tile("cam1", k)));
  }
  dds::Participant fusion(domain, "fusion");
  std::mutex mutex;
  std::vector<std::string> lockstep_got, realtime_got;
  dds::Reader<topics::GroundTiles> lockstep(
      fusion,
      [&](const auto& m, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        lockstep_got.push_back(m.camera_id() + "/" + std::to_string(m.frame_index()));
      },
      topics::GroundTilesForFusion::kProfile);
  dds::Reader<topics::GroundTiles> realtime(fusion, [&](const auto& m, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    realtime_got.push_back(m.camera_id() + "/" + std::to_string(m.frame_index()));
  });
  ASSERT_TRUE(WaitUntil(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);  // the histories first, then one tile more
        return lockstep_got.size() == 2 * kKept && realtime.MatchedWriters() == 2 && cam0.MatchedReaders() == 2;
      },
      10s));
  ASSERT_TRUE(cam0.Write(tile("cam0", kWritten + 1)));
  ASSERT_TRUE(WaitUntil(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return lockstep_got.size() == 2 * kKept + 1 && !realtime_got.empty();
      },
      10s));
  std::vector<std::string> expected;
  for (uint32_t k = kWritten - kKept + 1; k <= kWritten; ++k) {
    expected.push_back("cam0/" + std::to_string(k));
    expected.push_back("cam1/" + std::to_string(k));
  }
  expected.push_back("cam0/" + std::to_string(kWritten + 1));
  std::sort(expected.begin(), expected.end());
  std::lock_guard<std::mutex> lock(mutex);
  std::sort(lockstep_got.begin(), lockstep_got.end());
  EXPECT_EQ(lockstep_got, expected);
  EXPECT_EQ(realtime_got, (std::vector<std::string>{"cam0/" + std::to_string(kWritten + 1)}));
}

// The XML profiles, not the library defaults, set the QoS of each endpoint.
TEST(MessagesTest, QosComesFromTheXmlProfiles) {
  LoadSourceProfiles();
  dds::Participant participant(TestDomainId(), "qos");
  dds::Writer<topics::HarvestTargets> targets(participant);
  dds::Writer<topics::GroundTiles> tiles(participant);
  namespace fdds = eprosima::fastdds::dds;
  const fdds::DataWriterQos t = targets.get()->get_qos();
  EXPECT_EQ(t.reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(t.durability().kind, fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(t.history().depth, 256);
  const fdds::DataWriterQos g = tiles.get()->get_qos();
  EXPECT_EQ(g.reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(g.history().kind, fdds::KEEP_LAST_HISTORY_QOS);
  EXPECT_EQ(g.history().depth, 2);
  // Every reliable writer heartbeats each 50 ms (the library's default is 3 s), a raw one
  // (replay's, made without a profile) too.
  const eprosima::fastrtps::Duration_t fifty_ms(0, 50'000'000);
  EXPECT_EQ(t.reliable_writer_qos().times.heartbeatPeriod, fifty_ms);
  EndpointQos reliable;
  reliable.reliability = EndpointQos::Reliability::kReliable;
  dds::RawWriter raw(participant, "rt/qos_test", "asparagus_msgs::msg::dds_::Progress_", reliable);
  EXPECT_EQ(raw.get()->get_qos().reliable_writer_qos().times.heartbeatPeriod, fifty_ms);
}

// The transport file's participant profile is the one in use: shared memory with segments large
// enough for whole tiles, not the library's built-in transports.
TEST(MessagesTest, ParticipantUsesTheTransportOfTheXmlProfile) {
  LoadSourceProfiles();
  dds::Participant participant(TestDomainId(), "transport");
  const auto qos = participant.get()->get_qos();
  EXPECT_FALSE(qos.transport().use_builtin_transports);
  ASSERT_EQ(qos.transport().user_transports.size(), 2u);
  const auto* shm = dynamic_cast<const eprosima::fastdds::rtps::SharedMemTransportDescriptor*>(
      qos.transport().user_transports[0].get());
  ASSERT_NE(shm, nullptr);
  EXPECT_EQ(shm->segment_size(), 33554432u);
}

TEST(MessagesTest, TypeNamesFollowRos2Conventions) {
  EXPECT_EQ(asparagus_msgs::msg::GroundTilePubSubType().getName(), std::string("asparagus_msgs::msg::dds_::GroundTile_"));
  EXPECT_EQ(sensor_msgs::msg::ImagePubSubType().getName(), std::string("sensor_msgs::msg::dds_::Image_"));
  EXPECT_EQ(std::string(topics::Diagnostics::kName), "rt/diagnostics");
}

TEST(MessagesTest, TimeConversionKeepsNanosecondsAndNegativeStamps) {
  EXPECT_EQ(FromMsgTime(ToMsgTime(1'700'000'000'123'456'789)), 1'700'000'000'123'456'789);
  const auto t = ToMsgTime(-1);
  EXPECT_EQ(t.sec(), -1);
  EXPECT_EQ(t.nanosec(), 999'999'999u);
  EXPECT_EQ(FromMsgTime(t), -1);
}

}  // namespace
}  // namespace asparagus
