#include "camera_node/feature_slots.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace asparagus::camera {
namespace {

constexpr double kTriggerHz = 55;
constexpr double kFeaturesHz = 5;

// Trigger k of a 55 Hz clock started at an arbitrary wall-clock time, as the GigE cameras stamp it.
TimeNs Stamp(int64_t k) {
  return 1'765'000'000'123'456'789LL + std::llround(static_cast<double>(k) * 1e9 / kTriggerHz);
}

// The stamps a camera takes over `n` triggers; `idle(k)` / `dropped(k)` per trigger.
template <typename Idle, typename Dropped>
std::vector<TimeNs> Taken(FeatureSlots& slots, int n, Idle idle, Dropped dropped) {
  std::vector<TimeNs> out;
  for (int k = 0; k < n; ++k) {
    if (!dropped(k) && slots.Take(Stamp(k), idle(k))) out.push_back(Stamp(k));
  }
  return out;
}

TEST(FeatureSlotsTest, TakesTheFirstTriggerOfEverySlot) {
  FeatureSlots slots(kFeaturesHz, kTriggerHz);
  const std::vector<TimeNs> taken = Taken(slots, 550, [](int) { return true; }, [](int) { return false; });
  // 10 s of triggers from 123 ms into a slot: that slot is skipped (its first trigger came before
  // the camera's first frame), the next 50 slots taken.
  ASSERT_EQ(taken.size(), 50u);
  const TimeNs period = FromSeconds(1 / kFeaturesHz);
  for (size_t i = 0; i < taken.size(); ++i) {
    const TimeNs offset = taken[i] % period;
    EXPECT_LT(offset, FromSeconds(1 / kTriggerHz)) << "taken " << i;
    if (i > 0) {
      EXPECT_EQ(taken[i] / period, taken[i - 1] / period + 1) << "taken " << i;
    }
  }
  EXPECT_EQ(slots.skipped(), 1u);
}

// The previous behaviour took the next frame of the slot; its stamp was no other camera's.
TEST(FeatureSlotsTest, BusyWorkerOrDroppedFrameSkipsTheSlot) {
  FeatureSlots reference(kFeaturesHz, kTriggerHz);
  const std::vector<TimeNs> all = Taken(reference, 220, [](int) { return true; }, [](int) { return false; });
  const std::set<TimeNs> firsts(all.begin(), all.end());
  ASSERT_GE(all.size(), 19u);
  // Slot 5's first trigger comes while the worker is busy; slot 9's first trigger is dropped.
  const TimeNs busy_stamp = all[5], dropped_stamp = all[9];
  FeatureSlots slots(kFeaturesHz, kTriggerHz);
  const std::vector<TimeNs> taken = Taken(
      slots, 220, [&](int k) { return Stamp(k) != busy_stamp; }, [&](int k) { return Stamp(k) == dropped_stamp; });
  EXPECT_EQ(taken.size(), all.size() - 2);
  for (TimeNs t : taken) EXPECT_TRUE(firsts.count(t)) << "stamp " << t << " is not the first trigger of its slot";
  EXPECT_FALSE(std::set<TimeNs>(taken.begin(), taken.end()).count(busy_stamp));
  EXPECT_EQ(slots.skipped(), reference.skipped() + 2);
}

TEST(FeatureSlotsTest, AWorkerBusyForSeveralSlotsSkipsThemAll) {
  FeatureSlots reference(kFeaturesHz, kTriggerHz);
  const std::vector<TimeNs> all = Taken(reference, 220, [](int) { return true; }, [](int) { return false; });
  FeatureSlots slots(kFeaturesHz, kTriggerHz);
  // Busy from slot 3's first trigger to just before slot 6's: slots 3, 4, 5 skipped.
  const std::vector<TimeNs> taken = Taken(
      slots, 220, [&](int k) { return Stamp(k) < all[3] || Stamp(k) >= all[6]; }, [](int) { return false; });
  ASSERT_EQ(taken.size(), all.size() - 3);
  EXPECT_EQ(taken[3], all[6]);
  EXPECT_EQ(slots.skipped(), reference.skipped() + 3);
}

TEST(FeatureSlotsTest, FeaturesAtTheTriggerRateTakeEveryFrame) {
  FeatureSlots slots(kTriggerHz, kTriggerHz);
  const std::vector<TimeNs> taken = Taken(slots, 100, [](int) { return true; }, [](int) { return false; });
  EXPECT_EQ(taken.size(), 100u);
}

TEST(FeatureSlotsTest, BadRatesAreNamed) {
  try {
    FeatureSlots(0, kTriggerHz);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("features_rate_hz must be finite and > 0"), std::string::npos) << e.what();
  }
  try {
    FeatureSlots(kFeaturesHz, NAN);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trigger_rate_hz"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace asparagus::camera
