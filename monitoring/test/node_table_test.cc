#include "monitoring/node_table.h"

#include <gtest/gtest.h>

namespace asparagus::monitoring {
namespace {

const WriterGuid kCamWriter{1};
const WriterGuid kFusionWriter{2};

StatusReport Status(const std::string& name, uint8_t level, KeyValues values = {}) {
  StatusReport s;
  s.name = name;
  s.level = level;
  s.message = "fine";
  s.values = std::move(values);
  return s;
}

TimeNs Sec(double s) { return FromSeconds(s); }

const NodeView& Find(const std::vector<NodeView>& views, const std::string& name) {
  for (const NodeView& v : views) {
    if (v.name == name) return v;
  }
  throw std::runtime_error("no node " + name);
}

TEST(NodeTable, StateRateAndFiguresOfTheLastReport) {
  NodeTable t;
  for (int i = 0; i < 5; ++i) t.OnStatus(Sec(10 + 0.5 * i), Status("camera_node/cam0", 0), kCamWriter);
  t.OnStatus(Sec(12.5), Status("camera_node/cam0", 1, {{"frame_rate_hz", "55.0"}, {"frames_dropped", "3"},
                                                       {"trigger_to_tile_ms_p50", "12.5"}, {"trigger_to_tile_ms_p99", "20"},
                                                       {"trigger_to_tile_ms_max", "31"}, {"last_dropped_reason", "x"}}),
             kCamWriter);
  const NodeView v = Find(t.View(Sec(12.6)), "camera_node/cam0");
  EXPECT_EQ(v.state, NodeState::kWarn);
  EXPECT_NEAR(v.diagnostics_hz, 2.0, 1e-9);  // 6 reports over 2.5 s
  EXPECT_NEAR(v.report_age_s, 0.1, 1e-9);
  EXPECT_EQ(v.rates, (KeyValues{{"frame_rate_hz", "55.0"}}));
  EXPECT_EQ(v.drops, (KeyValues{{"frames_dropped", "3"}}));
  ASSERT_EQ(v.latencies.size(), 1u);
  EXPECT_EQ(v.latencies[0].name, "trigger_to_tile_ms");
  EXPECT_EQ(v.latencies[0].p50, "12.5");
  EXPECT_EQ(v.latencies[0].p99, "20");
  EXPECT_EQ(v.latencies[0].max, "31");
  EXPECT_FALSE(v.instants_hz);
}

TEST(NodeTable, StaleAfterTwoPeriodsButNotBeforeTheMinimum) {
  NodeTable t;  // stale_min_s 1, stale_periods 2
  for (int i = 0; i < 3; ++i) t.OnStatus(Sec(0.2 * i), Status("fast", 0), kCamWriter);      // 5 Hz: stale after 1 s
  for (int i = 0; i < 3; ++i) t.OnStatus(Sec(1.0 * i - 1.6), Status("slow", 0), kFusionWriter);  // 1 Hz: after 2 s
  // fast last reported at 0.4, slow at 0.4.
  EXPECT_EQ(Find(t.View(Sec(1.39)), "fast").state, NodeState::kOk);
  EXPECT_EQ(Find(t.View(Sec(1.41)), "fast").state, NodeState::kStale);
  EXPECT_EQ(Find(t.View(Sec(1.41)), "slow").state, NodeState::kOk);
  const NodeView slow = Find(t.View(Sec(2.5)), "slow");
  EXPECT_EQ(slow.state, NodeState::kStale);
  EXPECT_EQ(slow.message, "no report for 2.1 s (last: fine)");
}

TEST(NodeTable, ProgressKeepsANodeFreshAndGivesItsRate) {
  NodeTable t;
  t.OnStatus(Sec(0), Status("tracker_node", 0), kFusionWriter);
  for (int i = 0; i <= 100; ++i) {  // 20 Hz to 5 s
    t.OnProgress(Sec(0.05 * i), "tracker_node", NodeProgress{i, 0, 0, 0}, kFusionWriter);
  }
  const NodeView v = Find(t.View(Sec(5.0)), "tracker_node");
  EXPECT_EQ(v.state, NodeState::kOk);
  ASSERT_TRUE(v.instants_hz);
  EXPECT_NEAR(*v.instants_hz, 20.5, 1e-9);  // 41 reports within the 2 s window, ends included
  EXPECT_EQ(v.progress->stamp_ns, 100);
}

TEST(NodeTable, GoneOnceItsWritersLeftAndBackWhenItReportsAgain) {
  NodeTable t;
  t.OnStatus(Sec(0), Status("fusion_node", 2), kFusionWriter);
  t.OnStatus(Sec(0), Status("camera_node/cam0", 0), kCamWriter);
  t.SetPresentWriters(Sec(0.1), {kCamWriter});
  auto views = t.View(Sec(0.3));
  EXPECT_EQ(Find(views, "fusion_node").state, NodeState::kGone);
  EXPECT_EQ(Find(views, "fusion_node").message, "left the system 0.2 s ago (its DDS writers are gone)");
  EXPECT_EQ(Find(views, "camera_node/cam0").state, NodeState::kOk);
  const WriterGuid restarted{3};
  t.OnStatus(Sec(0.5), Status("fusion_node", 2), restarted);
  t.SetPresentWriters(Sec(0.6), {kCamWriter, restarted});
  EXPECT_EQ(Find(t.View(Sec(0.6)), "fusion_node").state, NodeState::kError);
}

TEST(NodeTable, ANodeThatCallsItselfStale) {
  NodeTable t;
  t.OnStatus(Sec(0), Status("camera_node/cam1", 3), kCamWriter);
  EXPECT_EQ(Find(t.View(Sec(0.1)), "camera_node/cam1").state, NodeState::kStale);
}

}  // namespace
}  // namespace asparagus::monitoring

namespace asparagus::monitoring {
namespace {

TEST(NodeTable, ANodeWithoutDiagnosticsGoesStaleByItsProgressOrOnlyWhenItLeaves) {
  NodeTable t;
  t.OnProgress(FromSeconds(0), "monitor", NodeProgress{}, WriterGuid{5});  // once, as the monitor does
  for (int i = 0; i < 5; ++i) t.OnProgress(FromSeconds(0.1 * i), "sim_odometry", NodeProgress{i, 0, 0, 0}, WriterGuid{6});
  auto views = t.View(FromSeconds(30));
  EXPECT_EQ(views[0].name, "monitor");
  EXPECT_EQ(views[0].state, NodeState::kOk);
  EXPECT_EQ(views[0].message, "no diagnostics (progress only)");
  EXPECT_EQ(views[1].state, NodeState::kStale);  // 10 Hz progress: stale 1 s after its last
  EXPECT_EQ(t.View(FromSeconds(1.39))[1].state, NodeState::kOk);
  t.SetPresentWriters(FromSeconds(31), {});
  EXPECT_EQ(t.View(FromSeconds(31))[0].state, NodeState::kGone);
}

}  // namespace
}  // namespace asparagus::monitoring
