#include "common/lockstep.h"

#include <gtest/gtest.h>

namespace asparagus {
namespace {

LockstepOptions Options() {
  LockstepOptions o;
  o.instant_nodes = {"cam0", "cam1", "fusion", "tracker"};
  o.calibration_users = {"cam0", "cam1", "fusion"};
  o.feature_senders = {"cam0", "cam1"};
  o.feature_receiver = o.calibrator = "calib";
  o.odometry_node = "odometry";
  o.ready_nodes = {"monitor"};
  return o;
}

NodeProgress At(TimeNs stamp, uint64_t outputs = 0, uint32_t version = 0, uint64_t inputs = 0) {
  NodeProgress p;
  p.stamp_ns = stamp;
  p.outputs = outputs;
  p.calibration_version = version;
  p.inputs = inputs;
  return p;
}

void ReportAll(LockstepGate& g, TimeNs stamp) {
  for (const char* n : {"cam0", "cam1", "fusion", "tracker", "calib", "odometry", "monitor"}) g.OnProgress(n, At(stamp));
}

TEST(LockstepGateTest, TriggerZeroWaitsForEveryProcessToStart) {
  LockstepGate g(Options());
  EXPECT_FALSE(g.Ready());
  ReportAll(g, 0);
  EXPECT_TRUE(g.Ready());
  // One process missing is named.
  LockstepGate h(Options());
  for (const char* n : {"cam0", "cam1", "fusion", "tracker", "calib", "odometry"}) h.OnProgress(n, At(0));
  EXPECT_FALSE(h.Ready());
  EXPECT_NE(h.Waiting(0).find("monitor to start"), std::string::npos) << h.Waiting(0);
}

TEST(LockstepGateTest, ATriggerIsFinishedWhenEveryInstantNodeHasFinishedIt) {
  LockstepGate g(Options());
  ReportAll(g, 0);
  for (const char* n : {"cam0", "cam1", "fusion"}) g.OnProgress(n, At(100));
  EXPECT_FALSE(g.Finished(100));
  EXPECT_NE(g.Waiting(100).find("tracker to finish 100"), std::string::npos);
  g.OnProgress("tracker", At(100));
  EXPECT_TRUE(g.Finished(100));
  EXPECT_FALSE(g.Finished(200));
}

TEST(LockstepGateTest, FeaturesSentMustAllBeConsumedAndTheNewestCalibrationSeen) {
  LockstepGate g(Options());
  ReportAll(g, 0);
  for (const char* n : {"fusion", "tracker"}) g.OnProgress(n, At(100));
  g.OnProgress("cam0", At(100, 1));
  g.OnProgress("cam1", At(100, 1));
  g.OnProgress("calib", At(100, 0, 0, 1));
  EXPECT_FALSE(g.Finished(100));
  EXPECT_NE(g.Waiting(100).find("calib to consume 1 more feature messages"), std::string::npos);
  g.OnProgress("calib", At(100, 1, 1, 2));  // consumed both, published version 1
  EXPECT_FALSE(g.Finished(100));
  EXPECT_NE(g.Waiting(100).find("calibration version 1 of calib to arrive"), std::string::npos);
  g.OnCalibration(1, 100);
  EXPECT_TRUE(g.Finished(100));
}

// A camera node killed and restarted counts its features from 0 again: the calibrator must still
// consume what its first life sent (without this, the gate stopped waiting for calib_node's solve
// and the cameras took its calibration 12 triggers late).
TEST(LockstepGateTest, FeaturesOfARestartedSenderCountOnFromItsEarlierLife) {
  LockstepGate g(Options());
  ReportAll(g, 0);
  for (const char* n : {"fusion", "tracker"}) g.OnProgress(n, At(100));
  g.OnProgress("cam0", At(100, 3));
  g.OnProgress("cam1", At(100, 3));
  g.OnProgress("calib", At(100, 0, 0, 6));
  EXPECT_TRUE(g.Finished(100));
  g.OnProgress("cam1", At(0, 0));  // restarted
  g.OnProgress("cam1", At(100, 1));  // one more feature message
  EXPECT_FALSE(g.Finished(100));
  EXPECT_NE(g.Waiting(100).find("calib to consume 1 more feature messages"), std::string::npos) << g.Waiting(100);
  g.OnProgress("calib", At(100, 0, 0, 7));
  EXPECT_TRUE(g.Finished(100));
  // A second restart adds its life too.
  g.OnProgress("cam1", At(0, 0));
  g.OnProgress("cam1", At(100, 2));
  EXPECT_NE(g.Waiting(100).find("calib to consume 2 more feature messages"), std::string::npos) << g.Waiting(100);
}

TEST(LockstepGateTest, ATriggerFiresOnceTheOdometryAndTheCalibrationThatAppliesToItAreThere) {
  LockstepGate g(Options());
  ReportAll(g, 0);
  EXPECT_FALSE(g.MayFire(100));
  g.OnProgress("odometry", At(100));
  EXPECT_TRUE(g.MayFire(100));
  g.OnCalibration(1, 150);  // applies from 150 on
  g.OnProgress("odometry", At(200));
  EXPECT_TRUE(g.MayFire(100));
  EXPECT_FALSE(g.MayFire(200));
  g.OnProgress("cam0", At(100, 0, 1));
  g.OnProgress("fusion", At(100, 0, 1));
  EXPECT_FALSE(g.MayFire(200));
  EXPECT_NE(g.Waiting(200).find("cam1 to take calibration version 1"), std::string::npos);
  g.OnProgress("cam1", At(100, 0, 1));
  EXPECT_TRUE(g.MayFire(200));
}

TEST(LockstepGateTest, OptionsWithoutCalibrationOrOdometry) {
  LockstepOptions o;
  o.instant_nodes = {"fusion"};
  LockstepGate g(o);
  g.OnProgress("fusion", At(0));
  EXPECT_TRUE(g.Ready());
  EXPECT_TRUE(g.MayFire(100));
  o.feature_senders = {"cam0"};
  EXPECT_THROW(LockstepGate{o}, std::invalid_argument);
  o = LockstepOptions{};
  EXPECT_THROW(LockstepGate{o}, std::invalid_argument);
}

// A camera restarted after calibration 2 was published: its first frame waits for calib_node's
// progress, then for version 2, though the progress came before the calibration.
TEST(CalibrationFollowerTest, ARestartedUserWaitsForTheCalibrationPublished) {
  CalibrationFollower f("calib_node");
  EXPECT_FALSE(f.MayProcess());
  EXPECT_EQ(f.Waiting(), "calib_node's progress (the calibration it published)");
  f.OnCalibratorProgress(2);
  EXPECT_FALSE(f.MayProcess());
  EXPECT_EQ(f.Waiting(), "calibration version 2 from calib_node");
  f.OnHeld(1);
  EXPECT_FALSE(f.MayProcess());
  f.OnHeld(2);
  EXPECT_TRUE(f.MayProcess());
  EXPECT_EQ(f.Waiting(), "");
  f.OnCalibratorProgress(1);  // an older progress, received late
  EXPECT_TRUE(f.MayProcess());
  f.OnCalibratorProgress(3);
  EXPECT_FALSE(f.MayProcess());
}

// Before any calibration (version 0, the nominal one) the calibrator's first progress suffices.
TEST(CalibrationFollowerTest, TheNominalCalibrationNeedsOnlyTheCalibratorHeard) {
  CalibrationFollower f("calib_node");
  f.OnCalibratorProgress(0);
  EXPECT_TRUE(f.MayProcess());
}

}  // namespace
}  // namespace asparagus
