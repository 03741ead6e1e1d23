#include "common/stamp_joiner.h"

#include <gtest/gtest.h>

namespace asparagus {
namespace {

using Joiner = StampJoiner<int>;

JoinOptions Options(config::Pacing pacing, int max_pending = 8) {
  JoinOptions o;
  o.sources = {"a", "b", "c"};
  o.pacing = pacing;
  o.wait_ns = 100;
  o.max_pending = max_pending;
  return o;
}

TEST(StampJoinerTest, ACompleteInstantGoesAtOnceWithTheOlderIncompleteOnes) {
  Joiner j(Options(config::REALTIME));
  Joiner::Ready ready;
  EXPECT_EQ(j.Add(0, 10, 1, 0, &ready), JoinAdded::kAccepted);
  for (int s = 0; s < 2; ++s) EXPECT_EQ(j.Add(s, 20, 2, 0, &ready), JoinAdded::kAccepted);
  EXPECT_TRUE(ready.empty());
  j.Add(2, 20, 3, 0, &ready);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_EQ(ready[0].stamp_ns, 10);
  EXPECT_EQ(ready[0].missing, (std::vector<int>{1, 2}));
  EXPECT_EQ(*ready[0].parts[0], 1);
  EXPECT_EQ(ready[1].stamp_ns, 20);
  EXPECT_TRUE(ready[1].complete());
  EXPECT_EQ(*ready[1].parts[2], 3);
  EXPECT_EQ(j.complete(), 1u);
  EXPECT_EQ(j.incomplete(), 1u);
}

TEST(StampJoinerTest, LateDuplicateOutOfOrderAndUnknownPartsAreRefused) {
  Joiner j(Options(config::REALTIME));
  Joiner::Ready ready;
  j.Add(0, 20, 0, 0, &ready);
  EXPECT_EQ(j.Add(0, 20, 0, 0, &ready), JoinAdded::kDuplicate);
  EXPECT_EQ(j.Add(0, 10, 0, 0, &ready), JoinAdded::kOutOfOrder);
  EXPECT_EQ(j.Add(3, 20, 0, 0, &ready), JoinAdded::kUnknownSource);
  EXPECT_EQ(j.Add(-1, 20, 0, 0, &ready), JoinAdded::kUnknownSource);
  j.Add(1, 20, 0, 0, &ready);
  j.Add(2, 20, 0, 0, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(j.Add(1, 20, 0, 0, &ready), JoinAdded::kLate);
  EXPECT_EQ(j.Add(1, 15, 0, 0, &ready), JoinAdded::kLate);
}

TEST(StampJoinerTest, RealtimeWaitRunsOutFromTheFirstPart) {
  Joiner j(Options(config::REALTIME));
  Joiner::Ready ready;
  j.Add(0, 10, 0, 1000, &ready);
  j.Add(0, 20, 0, 1050, &ready);
  j.Poll(1099, &ready);
  EXPECT_TRUE(ready.empty());
  j.Poll(1100, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].stamp_ns, 10);
  EXPECT_EQ(ready[0].first_part_ns, 1000);  // fusion's wait for the instant starts here
  j.Poll(1150, &ready);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_EQ(ready[1].stamp_ns, 20);
  EXPECT_EQ(ready[1].first_part_ns, 1050);
}

TEST(StampJoinerTest, NextDeadlineIsTheEarliestFirstPartPlusTheWait) {
  Joiner j(Options(config::REALTIME));
  Joiner::Ready ready;
  EXPECT_FALSE(j.NextDeadline());
  j.Expect(5, {true, true, true}, &ready);  // announced, no part yet: no wait runs
  EXPECT_FALSE(j.NextDeadline());
  j.Add(0, 20, 0, 1050, &ready);
  EXPECT_EQ(j.NextDeadline(), 1150);
  j.Add(1, 10, 0, 1000, &ready);  // an older instant's first part, arrived earlier
  EXPECT_EQ(j.NextDeadline(), 1100);
  j.Poll(1100, &ready);
  ASSERT_EQ(ready.size(), 2u);  // 10, and the announced 5 before it
  EXPECT_EQ(j.NextDeadline(), 1150);
  j.Poll(1150, &ready);
  EXPECT_FALSE(j.NextDeadline());
  Joiner lockstep(Options(config::LOCKSTEP));
  lockstep.Add(0, 10, 0, 1000, &ready);
  EXPECT_FALSE(lockstep.NextDeadline());
}

TEST(StampJoinerTest, LockstepWaitsForEveryPartHoweverLong) {
  Joiner j(Options(config::LOCKSTEP));
  Joiner::Ready ready;
  j.Add(0, 10, 0, 0, &ready);
  j.Add(1, 10, 0, 0, &ready);
  j.Poll(1'000'000'000'000, &ready);
  EXPECT_TRUE(ready.empty());
  j.Add(2, 10, 0, 2'000'000'000'000, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_TRUE(ready[0].complete());
}

TEST(StampJoinerTest, AnAnnouncementNamesThePartsToWaitFor) {
  Joiner j(Options(config::LOCKSTEP));
  Joiner::Ready ready;
  // Parts before the announcement: still waiting for the announcement or the third part.
  j.Add(0, 10, 0, 0, &ready);
  j.Add(2, 10, 0, 0, &ready);
  EXPECT_TRUE(ready.empty());
  j.Expect(10, {true, false, true}, &ready);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_TRUE(ready[0].complete());
  EXPECT_FALSE(ready[0].parts[1].has_value());
  // The announcement first; an instant that no source delivers goes at once, empty.
  j.Expect(20, {false, true, false}, &ready);
  EXPECT_EQ(ready.size(), 1u);
  j.Add(1, 20, 0, 0, &ready);
  ASSERT_EQ(ready.size(), 2u);
  j.Expect(30, {false, false, false}, &ready);
  ASSERT_EQ(ready.size(), 3u);
  EXPECT_EQ(ready[2].stamp_ns, 30);
  EXPECT_TRUE(ready[2].complete());
  // An announcement of an instant gone on is ignored.
  j.Expect(20, {true, true, true}, &ready);
  EXPECT_EQ(ready.size(), 3u);
  EXPECT_THROW(j.Expect(40, {true}, &ready), std::invalid_argument);
}

TEST(StampJoinerTest, PendingInstantsAreBounded) {
  Joiner j(Options(config::LOCKSTEP, 3));
  Joiner::Ready ready;
  for (TimeNs t = 1; t <= 5; ++t) j.Add(0, t, 0, 0, &ready);
  ASSERT_EQ(ready.size(), 2u);  // the two oldest, to keep 3
  EXPECT_EQ(ready[0].stamp_ns, 1);
  EXPECT_EQ(ready[1].stamp_ns, 2);
  EXPECT_EQ(j.pending(), 3u);
}

TEST(StampJoinerTest, UnusableOptionsAreNamed) {
  JoinOptions o = Options(config::REALTIME);
  o.sources = {"a", "a"};
  EXPECT_THROW(Joiner{o}, std::invalid_argument);
  o = Options(config::REALTIME);
  o.wait_ns = 0;
  EXPECT_THROW(Joiner{o}, std::invalid_argument);
  o.pacing = config::LOCKSTEP;
  EXPECT_NO_THROW(Joiner{o});
  o.max_pending = 0;
  EXPECT_THROW(Joiner{o}, std::invalid_argument);
  o = Options(config::REALTIME);
  o.sources.clear();
  EXPECT_THROW(Joiner{o}, std::invalid_argument);
}

}  // namespace
}  // namespace asparagus
