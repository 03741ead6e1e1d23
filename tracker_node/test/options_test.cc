#include <gtest/gtest.h>

#include <algorithm>

#include "common/config.h"
#include "common/rig.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {
namespace {

TEST(TrackerOptionsTest, TheShippedConfigurationMapsOntoTheOptions) {
  const std::string path = ASPARAGUS_SOURCE_DIR "/deploy/config/tracker_node.pbtxt";
  const auto config = LoadConfig<config::TrackerNodeConfig>(path);
  const config::Rig rig = LoadRig(ResolveConfigPath(path, config.rig_file()));
  const TrackerOptions o = ToTrackerOptions(config, rig);
  EXPECT_EQ(o.Problems(), "");
  EXPECT_EQ(o.tracking.confirm_frames(), 3u);
  EXPECT_EQ(o.tracking.max_score(), 2);
  EXPECT_EQ(o.ego_motion.window_px(), 17u);
  EXPECT_EQ(o.ego_motion.source(), config::FUSE);
  EXPECT_NO_THROW(Tracker{o});
}

TEST(TrackerOptionsTest, TheRigGivesTheHarvestWindowTheCutterAndTheRegionsExtent) {
  const config::Rig rig = LoadRig(ASPARAGUS_SOURCE_DIR "/deploy/config/rig.pbtxt");
  const TrackerRig r = ToTrackerRig(rig);
  EXPECT_EQ(r.harvest_min_m, 0.20);
  EXPECT_EQ(r.harvest_max_m, 0.25);
  EXPECT_EQ(r.cutter_x_m, rig.cutter().x_m());
  EXPECT_EQ(r.cut_height_m, 0.02);
  EXPECT_EQ(r.cycle_time_s, 0.3);
  EXPECT_EQ(r.view_x_min_m, rig.ground_region().x_min_m());
  EXPECT_EQ(r.view_x_max_m, rig.ground_region().x_max_m());
  EXPECT_LT(r.view_x_min_m, r.view_x_max_m);
}

TEST(TrackerOptionsTest, TheDefaultsPassTheirOwnRules) {
  EXPECT_EQ(TrackerOptions().Problems(), "");
  EXPECT_EQ(TrackerOptions().tracking.gate_chi2(), 16.3);
  EXPECT_EQ(TrackerOptions().ego_motion.max_corners(), 220u);
}

// confirm_frames and decision_height_sigma_m moved into `tracking`: a file of the old layout fails.
TEST(TrackerOptionsTest, AFileWithTheOldLayoutIsRefusedNamingTheField) {
  try {
    ParseConfig<config::TrackerNodeConfig>(
        "rig_file: 'r' dds { domain_id: 0 } confirm_frames: 3 diagnostics_rate_hz: 1 ego_motion {} tracking {}",
        "old.pbtxt");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("old.pbtxt:1:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("confirm_frames"), std::string::npos) << e.what();
  }
}

// The key names every field of both messages, at its default when unset: a default stated and one
// left out are one configuration.
TEST(TrackerOptionsTest, TheKeyHoldsEveryFieldExactly) {
  TrackerOptions stated;
  stated.tracking.set_gate_chi2(16.3);
  EXPECT_EQ(stated.Key(), TrackerOptions().Key());
  const std::string key = TrackerOptions().Key();
  const int lines = static_cast<int>(std::count(key.begin(), key.end(), '\n'));
  EXPECT_EQ(lines, config::EgoMotionConfig::descriptor()->field_count() +
                       config::TrackingConfig::descriptor()->field_count() + 7);
  EXPECT_NE(key.find("ego_motion.source=FUSE\n"), std::string::npos) << key;
  EXPECT_NE(key.find("tracking.confirm_frames=3\n"), std::string::npos) << key;
  EXPECT_NE(key.find("tracking.decision_height_sigma_m=0x1.0624dd2f1a9fcp-9\n"), std::string::npos) << key;
  EXPECT_NE(key.find("rig.cutter_x_m=-0x1.999999999999ap-1\n"), std::string::npos) << key;
}

TEST(TrackerOptionsTest, AMissingParameterIsNamed) {
  try {
    ParseConfig<config::TrackerNodeConfig>(
        "rig_file: 'r' dds { domain_id: 0 } diagnostics_rate_hz: 1 tracking { gate_chi2: 16 }",
        "test.pbtxt");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ego_motion"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("process_position_sigma_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace asparagus::tracker
