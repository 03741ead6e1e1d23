#include "fusion_node/stage_figures.h"

#include <gtest/gtest.h>

namespace asparagus::fusion {
namespace {

constexpr TimeNs kMs = 1'000'000;

TEST(StageFiguresTest, AnInstantGivesItsWaitFusionAndTriggerToHypotheses) {
  StageFigures f;
  Instant instant;
  instant.stamp_ns = 5000 * kMs;     // wall clock
  instant.first_tile_ns = 100 * kMs;  // monotonic
  FusionResult result;
  result.hypotheses.resize(3);
  f.AddInstant(instant, result, 104 * kMs, 106 * kMs, 5009 * kMs);
  EXPECT_DOUBLE_EQ(f.wait_ms.Max(), 4.0);
  EXPECT_DOUBLE_EQ(f.fuse_ms.Max(), 2.0);
  EXPECT_DOUBLE_EQ(f.trigger_to_hypotheses_ms.Max(), 9.0);
  EXPECT_EQ(f.instants, 1u);
  EXPECT_EQ(f.hypotheses, 3u);
  EXPECT_EQ(f.degraded, 0u);
  EXPECT_EQ(f.last_missing, "");
}

TEST(StageFiguresTest, ADegradedInstantNamesItsMissingCamerasAndOneWithoutTilesNoWait) {
  StageFigures f;
  Instant instant;
  instant.stamp_ns = 5000 * kMs;
  instant.missing_cameras = {"cam1", "cam2"};
  f.AddInstant(instant, FusionResult{}, 104 * kMs, 105 * kMs, 5002 * kMs);
  EXPECT_EQ(f.degraded, 1u);
  EXPECT_EQ(f.last_missing, "cam1,cam2");
  EXPECT_EQ(f.wait_ms.size(), 0u);
  EXPECT_EQ(f.fuse_ms.size(), 1u);
  instant.missing_cameras = {"cam0"};
  f.AddInstant(instant, FusionResult{}, 104 * kMs, 105 * kMs, 5002 * kMs);
  EXPECT_EQ(f.last_missing, "cam0");  // the last degraded instant's, not a list of all
}

}  // namespace
}  // namespace asparagus::fusion
