#include "calib_node/internal/instant_assembler.h"

#include <gtest/gtest.h>

namespace asparagus::calib {
namespace {

CameraFeatures Features(const std::string& camera, TimeNs stamp) {
  CameraFeatures f;
  f.camera_id = camera;
  f.stamp_ns = stamp;
  return f;
}

TEST(InstantAssemblerTest, CompleteInstantIsReleasedAtOnceWithOlderIncompleteOnes) {
  InstantAssembler a({"cam0", "cam1"}, config::REALTIME, 1000, 8);
  std::vector<InstantFeatures> ready;
  EXPECT_EQ(a.Add(Features("cam0", 10), 0, &ready), InstantAssembler::Added::kAccepted);
  EXPECT_EQ(a.Add(Features("cam0", 20), 1, &ready), InstantAssembler::Added::kAccepted);
  EXPECT_TRUE(ready.empty());
  a.Add(Features("cam1", 20), 2, &ready);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_EQ(ready[0].stamp_ns, 10);
  EXPECT_EQ(ready[0].cameras.size(), 1u);
  EXPECT_EQ(ready[1].stamp_ns, 20);
  EXPECT_EQ(ready[1].cameras.size(), 2u);
  EXPECT_EQ(a.complete(), 1u);
  EXPECT_EQ(a.incomplete(), 1u);
}

TEST(InstantAssemblerTest, LateAndDuplicateFeaturesAreRefused) {
  InstantAssembler a({"cam0", "cam1"}, config::REALTIME, 1000, 8);
  std::vector<InstantFeatures> ready;
  a.Add(Features("cam0", 10), 0, &ready);
  EXPECT_EQ(a.Add(Features("cam0", 10), 0, &ready), InstantAssembler::Added::kDuplicate);
  a.Add(Features("cam1", 10), 0, &ready);
  EXPECT_EQ(a.Add(Features("cam1", 5), 0, &ready), InstantAssembler::Added::kLate);
  EXPECT_EQ(a.Add(Features("cam1", 10), 0, &ready), InstantAssembler::Added::kLate);
}

TEST(InstantAssemblerTest, WaitRunningOutReleasesTheIncompleteInstant) {
  InstantAssembler a({"cam0", "cam1", "cam2"}, config::REALTIME, 1000, 8);
  std::vector<InstantFeatures> ready;
  a.Add(Features("cam0", 10), 0, &ready);
  a.Poll(999, &ready);
  EXPECT_TRUE(ready.empty());
  a.Poll(1000, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].cameras.size(), 1u);
}

TEST(InstantAssemblerTest, PendingInstantsAreBounded) {
  InstantAssembler a({"cam0", "cam1"}, config::REALTIME, 1000, 3);
  std::vector<InstantFeatures> ready;
  for (TimeNs t = 1; t <= 5; ++t) a.Add(Features("cam0", t), 0, &ready);
  ASSERT_EQ(ready.size(), 2u);  // the two oldest, to keep 3
  EXPECT_EQ(ready[0].stamp_ns, 1);
  EXPECT_EQ(ready[1].stamp_ns, 2);
}

TEST(InstantAssemblerTest, LockstepWaitsForEveryCameraAndListsThemInRigOrder) {
  InstantAssembler a({"cam0", "cam1"}, config::LOCKSTEP, 1000, 8);
  std::vector<InstantFeatures> ready;
  a.Add(Features("cam1", 10), 0, &ready);
  a.Poll(1'000'000'000, &ready);
  EXPECT_TRUE(ready.empty());
  EXPECT_EQ(a.Add(Features("cam9", 10), 0, &ready), InstantAssembler::Added::kUnknownCamera);
  a.Add(Features("cam0", 10), 0, &ready);
  ASSERT_EQ(ready.size(), 1u);
  ASSERT_EQ(ready[0].cameras.size(), 2u);
  EXPECT_EQ(ready[0].cameras[0].camera_id, "cam0");
  EXPECT_EQ(ready[0].cameras[1].camera_id, "cam1");
}

}  // namespace
}  // namespace asparagus::calib
