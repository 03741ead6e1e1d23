#include "sim/motion.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "sim/rig.h"

namespace asparagus::sim {
namespace {

TEST(MakeFrames, ConstantSpeedAndExactStamps) {
  const config::Rig rig = DefaultRig();
  MotionOptions o;
  const std::vector<FrameState> f = MakeFrames(rig, o, 111, 1);
  ASSERT_EQ(f.size(), 111u);
  EXPECT_EQ(f[55].stamp_ns - f[0].stamp_ns, kNsPerSecond);
  EXPECT_EQ(f[110].stamp_ns - f[0].stamp_ns, 2 * kNsPerSecond);
  EXPECT_EQ(f[1].stamp_ns - f[0].stamp_ns, 18181818);
  EXPECT_NEAR(f[55].T_field_rig.translation().x(), 1.5, 1e-9);
  EXPECT_NEAR(f[55].T_field_rig.translation().z(), 0, 1e-15);
  EXPECT_EQ(f[55].T_rig_cam.size(), 3u);
}

TEST(MakeFrames, SpeedChangeRampsToTheNewSpeed) {
  MotionOptions o;
  o.speed_changes.push_back({1.0, 0.5});
  const std::vector<FrameState> f = MakeFrames(DefaultRig(), o, 166, 1);
  // 1 s at 1.5, 0.5 s ramp (mean 1.0), 1.5 s... check the speed over the last 0.5 s.
  const double v = (f[165].T_field_rig.translation().x() - f[137].T_field_rig.translation().x()) /
                   (f[165].time_s - f[137].time_s);
  EXPECT_NEAR(v, 0.5, 1e-6);
  EXPECT_NEAR(f[55].T_field_rig.translation().x(), 1.5, 1e-9);
}

TEST(MakeFrames, KnockMovesOnlyThatCameraFromItsTime) {
  MotionOptions o;
  Knock k;
  k.camera = 1;
  k.time_s = 0.5;
  k.rotation_deg = {1, 0, 0};
  o.knocks.push_back(k);
  const std::vector<FrameState> f = MakeFrames(DefaultRig(), o, 56, 1);
  EXPECT_TRUE(f[27].T_rig_cam[1].isApprox(f[0].T_rig_cam[1]));
  EXPECT_FALSE(f[28].T_rig_cam[1].isApprox(f[0].T_rig_cam[1]));
  const Eigen::AngleAxisd delta((f[0].T_rig_cam[1].inverse() * f[28].T_rig_cam[1]).linear());
  EXPECT_NEAR(delta.angle(), M_PI / 180, 1e-12);
  EXPECT_TRUE(f[55].T_rig_cam[0].isApprox(f[0].T_rig_cam[0]));
}

TEST(MakeFrames, DropsAndBumps) {
  MotionOptions o;
  o.drops.push_back({2, 5});
  o.drop_probability = 0.1;
  o.bumps = true;
  const std::vector<FrameState> f = MakeFrames(DefaultRig(), o, 1000, 4);
  EXPECT_FALSE(f[5].delivered[2]);
  int dropped = 0;
  double max_z = 0;
  for (const FrameState& s : f) {
    for (bool d : s.delivered) dropped += !d;
    max_z = std::max(max_z, std::abs(s.T_field_rig.translation().z()));
  }
  EXPECT_NEAR(dropped / 3000.0, 0.1, 0.03);
  EXPECT_GT(max_z, 0.001);
  EXPECT_LE(max_z, 0.005);
}

TEST(MakeFrames, RejectsBadOptions) {
  MotionOptions o;
  o.speed_mps = 3;
  EXPECT_THROW(MakeFrames(DefaultRig(), o, 10, 1), std::invalid_argument);
  o.speed_mps = 1;
  o.knocks.push_back({});
  o.knocks.back().camera = 3;
  EXPECT_THROW(MakeFrames(DefaultRig(), o, 10, 1), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::sim
