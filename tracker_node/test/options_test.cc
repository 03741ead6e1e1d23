#include <gtest/gtest.h>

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
  EXPECT_EQ(o.confirm_frames, 3);
  EXPECT_DOUBLE_EQ(o.harvest_min_m, 0.20);
  EXPECT_DOUBLE_EQ(o.harvest_max_m, 0.25);
  EXPECT_DOUBLE_EQ(o.cut_height_m, 0.02);
  EXPECT_DOUBLE_EQ(o.cycle_time_s, 0.3);
  EXPECT_DOUBLE_EQ(o.view_x_min_m, rig.ground_region().x_min_m());
  EXPECT_EQ(o.motion_source, MotionSource::kFuse);
  EXPECT_NO_THROW(Tracker{o});
}

TEST(TrackerOptionsTest, AMissingParameterIsNamed) {
  try {
    ParseConfig<config::TrackerNodeConfig>(
        "rig_file: 'r' dds { domain_id: 0 } confirm_frames: 3 decision_height_sigma_m: 0.002 "
        "diagnostics_rate_hz: 1 tracking { gate_chi2: 16 }",
        "test.pbtxt");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ego_motion"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("process_position_sigma_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace asparagus::tracker
