// ClockJumpDetector on hand-made readings of both clocks.
#include "common/clock_jump.h"

#include <gtest/gtest.h>

namespace asparagus {
namespace {

constexpr TimeNs kS = kNsPerSecond;

TEST(ClockJumpDetectorTest, DriftAndSchedulingWithinTheToleranceAreNoJump) {
  ClockJumpDetector clock(kS / 2);
  EXPECT_EQ(clock.Observe(1000 * kS, 5 * kS), 0);  // the first reading
  EXPECT_EQ(clock.Observe(1001 * kS + kS / 4, 6 * kS), 0);
  EXPECT_EQ(clock.Observe(1002 * kS, 7 * kS), 0);
  EXPECT_EQ(clock.jumps(), 0u);
}

TEST(ClockJumpDetectorTest, AStepEitherWayIsMeasuredAgainstTheMonotonicClock) {
  ClockJumpDetector clock(kS / 2);
  clock.Observe(1000 * kS, 5 * kS);
  // One second later on the monotonic clock, the wall clock says an hour and a second.
  EXPECT_EQ(clock.Observe(4601 * kS, 6 * kS), 3600 * kS);
  EXPECT_EQ(clock.jumps(), 1u);
  EXPECT_EQ(clock.last_jump_ns(), 3600 * kS);
  EXPECT_EQ(clock.last_jump_at_ns(), 6 * kS);
  EXPECT_EQ(clock.Observe(4602 * kS, 7 * kS), 0);  // runs on from the new offset
  EXPECT_EQ(clock.Observe(4600 * kS, 8 * kS), -3 * kS);
  EXPECT_EQ(clock.jumps(), 2u);
  EXPECT_EQ(clock.last_jump_ns(), -3 * kS);
}

}  // namespace
}  // namespace asparagus
