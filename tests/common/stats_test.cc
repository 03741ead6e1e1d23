#include <gtest/gtest.h>

#include "common/stats.h"

namespace asparagus {
namespace {

TEST(RecentPercentilesTest, NearestRankQuantiles) {
  RecentPercentiles p(100);
  for (int i = 1; i <= 100; ++i) p.Add(i);
  EXPECT_DOUBLE_EQ(p.Quantile(0.5), 50);
  EXPECT_DOUBLE_EQ(p.Quantile(0.99), 99);
  EXPECT_DOUBLE_EQ(p.Quantile(1.0), 100);
  EXPECT_DOUBLE_EQ(p.Max(), 100);
}

TEST(RecentPercentilesTest, KeepsOnlyTheNewestSamples) {
  RecentPercentiles p(4);
  for (int i = 1; i <= 10; ++i) p.Add(i);  // keeps 7, 8, 9, 10
  EXPECT_EQ(p.size(), 4u);
  EXPECT_EQ(p.total(), 10u);
  EXPECT_DOUBLE_EQ(p.Quantile(0), 7);
  EXPECT_DOUBLE_EQ(p.Max(), 10);
}

TEST(RecentPercentilesTest, EmptyIsZero) {
  RecentPercentiles p;
  EXPECT_DOUBLE_EQ(p.Quantile(0.5), 0);
}

}  // namespace
}  // namespace asparagus
