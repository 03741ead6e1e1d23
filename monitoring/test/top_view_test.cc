#include "monitoring/top_view.h"

#include <gtest/gtest.h>

namespace asparagus::monitoring {
namespace {

TEST(TopView, OneBlockPerNodeAndTheProblemsFirst) {
  NodeView n;
  n.name = "fusion_node";
  n.state = NodeState::kStale;
  n.report_age_s = 3.04;
  n.diagnostics_hz = 2;
  n.message = "no report for 3.0 s";
  n.rates = {{"frame_rate_hz", "55"}};
  n.drops = {{"tiles_dropped", "4"}, {"tiles_late", "1"}};
  n.latencies = {{"fuse_ms", "3.1", "7.9", "12"}};
  const auto lines = RenderTop({"asparagus_top", {"rt/diagnostics: no writer"}, {n}}, 0);
  ASSERT_EQ(lines.size(), 7u);
  EXPECT_EQ(lines[1], "! rt/diagnostics: no writer");
  EXPECT_EQ(lines[3], "fusion_node" + std::string(16, ' ') + "STALE     3.0    2.00  no report for 3.0 s");
  EXPECT_EQ(lines[4], "    rates    frame_rate_hz=55");
  EXPECT_EQ(lines[5], "    drops    tiles_dropped=4  tiles_late=1");
  EXPECT_EQ(lines[6], "    latency  fuse 3.1/7.9/12  (ms p50/p99/max)");
}

TEST(TopView, SaysSoWhenNoNodeReportedAndCutsToTheWidth) {
  const auto lines = RenderTop({"asparagus_top  domain 7", {}, {}}, 10);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "asparagus_");
  EXPECT_EQ(lines[1], "no node ha");
}

}  // namespace
}  // namespace asparagus::monitoring
