// The path from calib_node's features topic to the calibrator (feeder.h, feature_check.h): checks,
// join, queue, feed rate, progress and status, each against counts worked out by hand.
#include "calib_node/feeder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "calib_node/feature_check.h"
#include "calib_node/test/synthetic.h"
#include "common/rig.h"

namespace asparagus::calib {
namespace {

constexpr TimeNs kMs = 1000000;

CameraFeatures Features(const std::string& camera, TimeNs stamp, int keypoints = 2) {
  CameraFeatures f;
  f.camera_id = camera;
  f.stamp_ns = stamp;
  f.image_width_px = 1024;
  f.image_height_px = 768;
  for (int k = 0; k < keypoints; ++k) f.keypoints.push_back({10.0f * k, 5.0f, 31, 0, 1});
  f.descriptors = cv::Mat(keypoints, 32, CV_8UC1, cv::Scalar(0));
  return f;
}

config::CalibNodeConfig NodeConfig() {
  config::CalibNodeConfig c;
  c.set_solve_rate_hz(1);
  *c.mutable_solve() = test::TestSolveOptions();  // 4 instants per solve
  c.set_instant_wait_s(0.5);
  c.set_max_queued_instants(3);
  return c;
}

TEST(FeatureCheckTest, EveryProblemIsNamed) {
  const RigCameras cameras = CamerasOf(test::TrueRig());
  EXPECT_EQ(CheckEncoding("cam0", {"orb", 32, 3, 96}, cameras), "");
  EXPECT_EQ(CheckEncoding("cam9", {"orb", 32, 3, 96}, cameras), "unknown camera 'cam9'");
  EXPECT_EQ(CheckEncoding("cam0", {"sift", 128, 3, 384}, cameras),
            "camera 'cam0': descriptors 'sift' of 128 bytes (need 'orb' of 32)");
  EXPECT_EQ(CheckEncoding("cam0", {"orb", 32, 3, 91}, cameras),
            "camera 'cam0': 3 keypoints but 91 descriptor bytes (need 96)");

  EXPECT_EQ(CheckFeatures(Features("cam1", 0), cameras), "");
  CameraFeatures f = Features("cam1", 0);
  f.image_width_px = 640;
  EXPECT_EQ(CheckFeatures(f, cameras), "camera 'cam1': image 640x768 differs from the rig config's 1024x768");
  f = Features("cam1", 0);
  f.descriptors = cv::Mat(1, 32, CV_8UC1);
  EXPECT_EQ(CheckFeatures(f, cameras), "camera 'cam1': 2 keypoints but descriptors of 1x32 (need 32-byte ORB rows)");
  f = Features("cam1", 0, 3);
  f.keypoints[2].y_px = std::nanf("");
  EXPECT_EQ(CheckFeatures(f, cameras), "camera 'cam1': keypoint 2 at (20.000000, nan) is not finite");
  f = Features("cam1", 0, 3);
  f.keypoints[1].x_px = 1024;  // the last pixel's centre is 1023
  EXPECT_EQ(CheckFeatures(f, cameras), "camera 'cam1': keypoint 1 at (1024.000000, 5.000000) is outside the image");
}

TEST(InstantQueueTest, TheOldestGoesBeyondCapacityAndItsMessagesAreCounted) {
  InstantQueue q(2);
  InstantFeatures a{10, {Features("cam0", 10), Features("cam1", 10)}}, b{20, {Features("cam0", 20)}};
  EXPECT_EQ(q.Push(a), 0u);
  EXPECT_EQ(q.Push(b), 0u);
  EXPECT_EQ(q.Push(InstantFeatures{30, {}}), 2u);  // a's two camera messages
  EXPECT_EQ(q.overflow(), 1u);
  EXPECT_EQ(q.Pop()->stamp_ns, 20);
  EXPECT_EQ(q.Pop()->stamp_ns, 30);
  EXPECT_FALSE(q.Pop().has_value());
}

TEST(FeedLimitTest, MinFeedIntervalAndSkipsByTriggerStamp) {
  config::CalibNodeConfig c = NodeConfig();
  c.set_solve_rate_hz(0.5);
  // 0.9 / (0.5 Hz * 4 instants) = 0.45 s.
  EXPECT_EQ(MinFeedInterval(c), 450 * kMs);
  FeedLimit limit(MinFeedInterval(c));
  EXPECT_TRUE(limit.Admit(0));
  EXPECT_FALSE(limit.Admit(200 * kMs));
  EXPECT_FALSE(limit.Admit(449 * kMs));
  EXPECT_TRUE(limit.Admit(450 * kMs));
  EXPECT_FALSE(limit.Admit(800 * kMs));  // 0.35 s after the last fed one (0.45 s)
  EXPECT_TRUE(limit.Admit(900 * kMs));
}

// A feeder started from a calibration (version 3) persisted at `stamp_ns`; 225 ms between fed
// instants at least, 8 queued.
std::unique_ptr<Feeder> FeederPersistedAt(TimeNs stamp_ns) {
  const config::Rig rig = test::TrueRig();
  Calibration persisted = NominalCalibration(rig);
  persisted.version = 3;
  persisted.stamp_ns = stamp_ns;
  const Calibrator calibrator(rig, test::TestSolveOptions(), persisted);
  config::CalibNodeConfig config = NodeConfig();
  config.set_max_queued_instants(8);
  return std::make_unique<Feeder>(config, rig, calibrator, true);
}

// A node restarted from a calibration persisted at 1 s: its writers' history delivers the instants
// before it again, and the next admitted one is the one its predecessor would have fed.
TEST(FeederTest, ARestartFromAPersistedCalibrationSkipsTheRedeliveredInstantsItHolds) {
  std::unique_ptr<Feeder> restarted = FeederPersistedAt(1000 * kMs);
  Feeder& feeder = *restarted;
  for (TimeNs t : {800, 1000, 1200}) {
    for (const char* cam : {"cam0", "cam1", "cam2"}) feeder.Add(Features(cam, t * kMs), 0, true);
  }
  for (const char* cam : {"cam0", "cam1", "cam2"}) feeder.Add(Features(cam, 1300 * kMs), 0, false);
  InstantFeatures instant;
  EXPECT_FALSE(feeder.Take(&instant));  // 800 ms: in the persisted calibration
  EXPECT_FALSE(feeder.Take(&instant));  // 1000 ms: its last instant
  EXPECT_FALSE(feeder.Take(&instant));  // 1200 ms: 200 ms after it, as the predecessor skipped it
  EXPECT_TRUE(feeder.Take(&instant));
  EXPECT_EQ(instant.stamp_ns, 1300 * kMs);
  EXPECT_EQ(feeder.status().instants_skipped, 3u);
}

// The same persisted calibration, then a drive whose instants are all new (written after the start)
// and older than it (the same clock as the earlier drive, or a clock set back): fed as from a fresh
// start, the feed interval counting from the first.
TEST(FeederTest, NewInstantsOlderThanAPersistedCalibrationAreFed) {
  std::unique_ptr<Feeder> restarted = FeederPersistedAt(5000 * kMs);
  Feeder& feeder = *restarted;
  for (TimeNs t : {200, 300, 500}) {
    for (const char* cam : {"cam0", "cam1", "cam2"}) feeder.Add(Features(cam, t * kMs), 0);
  }
  InstantFeatures instant;
  ASSERT_TRUE(feeder.Take(&instant));
  EXPECT_EQ(instant.stamp_ns, 200 * kMs);
  EXPECT_FALSE(feeder.Take(&instant));  // 100 ms after the last fed
  ASSERT_TRUE(feeder.Take(&instant));
  EXPECT_EQ(instant.stamp_ns, 500 * kMs);
}

TEST(StatusTest, HealthAndMessage) {
  SolveStatus s;
  s.calibrator.state = "calibrating";
  EXPECT_EQ(Summarise(s).health, Health::kWarn);
  EXPECT_EQ(Summarise(s).message, "calibrating, calibration version 0 (nominal)");
  s.calibrator.state = "monitoring";
  s.version = 2;
  EXPECT_EQ(Summarise(s).health, Health::kOk);
  EXPECT_EQ(Summarise(s).message, "monitoring, calibration version 2");
  s.last_rejected = true;
  s.last_result = "only 12 points (need 300); calibration kept";
  EXPECT_EQ(Summarise(s).health, Health::kWarn);
  EXPECT_EQ(Summarise(s).message, "monitoring, calibration version 2; only 12 points (need 300); calibration kept");
  s.persist_problem = "/var/lib/x.tmp: No space left on device";
  EXPECT_EQ(Summarise(s).health, Health::kError);
  EXPECT_EQ(Summarise(s).message, "monitoring, calibration version 2; not persisted: /var/lib/x.tmp: No space left on device");
  s.calibrator.last_epipolar = {{0, 1, 40, 0.3}, {0, 2, 35, 1.7}, {1, 2, 50, 0.4}};
  EXPECT_EQ(WorstEpipolarPx(s), 1.7);
}

TEST(FeederTest, FeaturesBecomeInstantsAndTheProgressCountsEveryMessage) {
  const config::Rig rig = test::TrueRig();
  const Calibrator calibrator(rig, test::TestSolveOptions());
  Feeder feeder(NodeConfig(), rig, calibrator, false);
  EXPECT_EQ(feeder.progress().outputs, 0u);
  EXPECT_EQ(feeder.progress().calibration_version, 0u);
  // Instant 100 ms complete; a duplicate of it; a late message for it once it has gone on.
  for (const char* cam : {"cam0", "cam1", "cam2"}) EXPECT_EQ(feeder.Add(Features(cam, 100 * kMs), 0), Feeder::Arrival::kJoined);
  EXPECT_EQ(feeder.Add(Features("cam1", 100 * kMs), 0), Feeder::Arrival::kLate);
  EXPECT_EQ(feeder.Refuse("camera 'cam0': descriptors 'sift' of 128 bytes (need 'orb' of 32)"), Feeder::Arrival::kRefused);
  CameraFeatures bad = Features("cam2", 200 * kMs);
  bad.image_height_px = 480;
  EXPECT_EQ(feeder.Add(bad, 0), Feeder::Arrival::kRefused);
  // Instant 200 ms lacks cam2: released when its wait (0.5 s) runs out.
  EXPECT_EQ(feeder.Add(Features("cam0", 200 * kMs), 10 * kMs), Feeder::Arrival::kJoined);
  EXPECT_EQ(feeder.Add(Features("cam1", 200 * kMs), 10 * kMs), Feeder::Arrival::kJoined);
  EXPECT_EQ(feeder.Add(Features("cam1", 200 * kMs), 10 * kMs), Feeder::Arrival::kDuplicate);
  feeder.Poll(300 * kMs);
  FeatureCounters c = feeder.counters();
  EXPECT_EQ(c.instants_incomplete, 0u);
  feeder.Poll(600 * kMs);
  c = feeder.counters();
  EXPECT_EQ(c.received, 9u);
  EXPECT_EQ(c.dropped, 2u);
  EXPECT_EQ(c.late, 1u);
  EXPECT_EQ(c.duplicate, 1u);
  EXPECT_EQ(c.last_dropped_reason, "camera 'cam2': image 1024x480 differs from the rig config's 1024x768");
  EXPECT_EQ(c.instants_complete, 1u);
  EXPECT_EQ(c.instants_incomplete, 1u);
  // The four messages consumed here: late, two refused, duplicate.
  EXPECT_EQ(feeder.progress().inputs, 4u);

  // Both instants go to the calibrator (4 instants per solve at 1 Hz: 225 ms apart at least).
  InstantFeatures instant;
  ASSERT_TRUE(feeder.HasQueued());
  ASSERT_TRUE(feeder.Take(&instant));
  EXPECT_EQ(instant.stamp_ns, 100 * kMs);
  feeder.Fed(instant, {Update::Kind::kBuffered, ""}, calibrator, 0.1, "");
  EXPECT_EQ(feeder.progress().stamp_ns, 100 * kMs);
  EXPECT_EQ(feeder.progress().inputs, 7u);
  // 200 ms is 100 ms after the last fed instant: skipped, its two messages consumed.
  ASSERT_FALSE(feeder.Take(&instant));
  EXPECT_EQ(feeder.progress().stamp_ns, 200 * kMs);
  EXPECT_EQ(feeder.progress().inputs, 9u);
  EXPECT_EQ(feeder.status().instants_fed, 1u);
  EXPECT_EQ(feeder.status().instants_skipped, 1u);
  EXPECT_FALSE(feeder.HasQueued());
}

TEST(FeederTest, AFullQueueDropsTheOldestInstantAndConsumesItsMessages) {
  const config::Rig rig = test::TrueRig();
  const Calibrator calibrator(rig, test::TestSolveOptions());
  Feeder feeder(NodeConfig(), rig, calibrator, false);  // 3 queued at most
  for (int t = 1; t <= 5; ++t) {
    for (const char* cam : {"cam0", "cam1", "cam2"}) feeder.Add(Features(cam, t * 300 * kMs), 0);
  }
  EXPECT_EQ(feeder.counters().queue_overflow, 2u);
  EXPECT_EQ(feeder.progress().inputs, 6u);
  InstantFeatures instant;
  ASSERT_TRUE(feeder.Take(&instant));
  EXPECT_EQ(instant.stamp_ns, 900 * kMs);
}

TEST(FeederTest, AcceptedCalibrationsAreOutputsWithTheirVersionAndPersistProblem) {
  const config::Rig truth = test::TrueRig();
  config::CalibSolveOptions options = test::TestSolveOptions();
  options.set_baseline_m((ToPose(truth.camera(0).t_rig_cam()).translation() -
                          ToPose(truth.camera(2).t_rig_cam()).translation()).norm());
  Calibrator calibrator(PerturbedRig(truth, 1.5, 0.01, 3), options);
  config::CalibNodeConfig config = NodeConfig();
  *config.mutable_solve() = options;
  config.set_max_queued_instants(64);
  config.set_solve_rate_hz(2);  // 5 Hz instants all fed: 0.9 / (2 Hz * 4) = 0.11 s
  Feeder feeder(config, truth, calibrator, false);
  for (const InstantFeatures& i : test::MakeInstants(truth, {})) {
    for (CameraFeatures f : i.cameras) {
      f.stamp_ns += 1000 * kMs;  // the scene's first instant is at 0, which no trigger is
      EXPECT_EQ(feeder.Add(f, 0), Feeder::Arrival::kJoined);
    }
  }
  int fed = 0;
  InstantFeatures instant;
  while (feeder.HasQueued()) {
    ASSERT_TRUE(feeder.Take(&instant));
    const Update update = calibrator.AddInstant(instant);
    feeder.Fed(instant, update, calibrator, 12.5, update.kind == Update::Kind::kAccepted ? "disk full" : "");
    ++fed;
  }
  EXPECT_EQ(fed, 4);
  EXPECT_EQ(feeder.progress().outputs, 1u);
  EXPECT_EQ(feeder.progress().calibration_version, 1u);
  EXPECT_EQ(feeder.progress().inputs, 12u);
  EXPECT_EQ(feeder.status().version, 1u);
  EXPECT_EQ(feeder.status().calibrator.state, "monitoring");
  EXPECT_EQ(feeder.status().last_solve_ms, 12.5);
  EXPECT_EQ(feeder.status().persist_problem, "disk full");
  EXPECT_EQ(feeder.status().last_result.rfind("calibration 1: ", 0), 0u) << feeder.status().last_result;
}

}  // namespace
}  // namespace asparagus::calib
