#include "fusion_node/run_state.h"

#include <gtest/gtest.h>

#include "fusion_node/fusion_state.pb.h"

namespace asparagus::fusion {
namespace {

constexpr TimeNs kMs = 1'000'000;

// Which of 40 instants 18 ms apart (55 Hz) send an image at 27.5 Hz (every second one, 36 ms: the
// next is due 27 ms after one sent), from instant `from` on, with `schedule`.
std::vector<int> Sent(ImageSchedule& schedule, int from) {
  std::vector<int> sent;
  for (int k = from; k < 40; ++k) {
    if (schedule.Take(1000 * kMs + k * 18 * kMs, true)) sent.push_back(k);
  }
  return sent;
}

TEST(ImageScheduleTest, SendsAtMostOncePerPeriod) {
  ImageSchedule schedule(36 * kMs);
  const std::vector<int> sent = Sent(schedule, 0);
  ASSERT_EQ(sent.size(), 20u);
  for (size_t i = 0; i < sent.size(); ++i) EXPECT_EQ(sent[i], static_cast<int>(2 * i));
  ImageSchedule never(0);
  EXPECT_FALSE(never.Take(1000 * kMs, true));
  ImageSchedule no_image(36 * kMs);
  EXPECT_FALSE(no_image.Take(1000 * kMs, false));
  EXPECT_TRUE(no_image.Take(1018 * kMs, true));  // the next instant with an image
}

// A node restarted after instant 16 (an image sent at 16) with the saved schedule sends the same
// images as the run without the restart; the guard: a fresh schedule sends at 17.
TEST(ImageScheduleTest, ARestoredScheduleGoesOnAsTheUninterruptedOne) {
  ImageSchedule whole(36 * kMs);
  const std::vector<int> all = Sent(whole, 0);
  ImageSchedule before(36 * kMs);
  for (int k = 0; k <= 16; ++k) before.Take(1000 * kMs + k * 18 * kMs, true);
  RunState state;
  state.next_image_stamp_ns = before.next_ns();
  const std::vector<std::string> cameras = {"cam0"};
  std::string problem;
  const auto loaded = ParseRunState(SerializeRunState(state, cameras), cameras, &problem);
  ASSERT_TRUE(loaded) << problem;
  ImageSchedule restored(36 * kMs);
  restored.set_next_ns(loaded->next_image_stamp_ns);
  const std::vector<int> after = Sent(restored, 17);
  EXPECT_EQ(after, std::vector<int>(all.begin() + 9, all.end()));  // 18, 20, ..., 38
  ImageSchedule afresh(36 * kMs);
  EXPECT_EQ(Sent(afresh, 17).front(), 17);
}

TEST(RunStateTest, RoundTripsEveryField) {
  RunState s;
  s.published_through_ns = 1'700'000'000'123'456'789;
  s.outputs = 42;
  s.calibration_version = 3;
  s.next_image_stamp_ns = 1'700'000'000'150'000'000;
  s.calibrations["cam0"] = {2, 3};
  s.calibrations["cam2"] = {3};
  const std::vector<std::string> cameras = {"cam0", "cam1", "cam2"};
  std::string problem;
  const auto got = ParseRunState(SerializeRunState(s, cameras), cameras, &problem);
  ASSERT_TRUE(got) << problem;
  EXPECT_EQ(got->published_through_ns, 1'700'000'000'123'456'789);
  EXPECT_EQ(got->outputs, 42u);
  EXPECT_EQ(got->calibration_version, 3u);
  EXPECT_EQ(got->next_image_stamp_ns, 1'700'000'000'150'000'000);
  EXPECT_EQ(got->calibrations, s.calibrations);
}

TEST(RunStateTest, RefusesBytesOfAnotherRigOrNoState) {
  const std::vector<std::string> cameras = {"cam0", "cam1"};
  std::string problem;
  EXPECT_FALSE(ParseRunState("\xff\xff\xff garbage", cameras, &problem));
  EXPECT_EQ(problem, "does not parse as a fusion_node state");
  EXPECT_FALSE(ParseRunState(SerializeRunState(RunState{}, {"cam0"}), cameras, &problem));
  EXPECT_EQ(problem, "a state of another rig (its cameras differ from this rig's)");
  proto::FusionState p;
  p.add_camera_ids("cam0");
  p.add_camera_ids("cam1");
  p.add_calibrations()->set_camera_id("cam7");
  EXPECT_FALSE(ParseRunState(p.SerializeAsString(), cameras, &problem));
  EXPECT_EQ(problem, "calibration versions of camera 'cam7', which the rig lacks");
  p.clear_calibrations();
  p.set_published_through_ns(-5);
  EXPECT_FALSE(ParseRunState(p.SerializeAsString(), cameras, &problem));
  EXPECT_EQ(problem, "a negative stamp");
}

}  // namespace
}  // namespace asparagus::fusion
