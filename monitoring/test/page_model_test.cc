#include "monitoring/page_model.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace asparagus::monitoring {
namespace {

using nlohmann::json;

// 1 mm pixels, the region from (0.1, -0.2) m: rig point (x, y) is pixel (1000 (x - 0.1), 1000 (y + 0.2)).
GroundGrid Grid() {
  GroundGrid g;
  g.origin_x_m = 0.1;
  g.origin_y_m = -0.2;
  g.resolution_m_per_px = 0.001;
  g.width_px = 400;
  g.height_px = 300;
  return g;
}

PageModel Model(bool with_region = true) {
  PageOptions o;
  if (with_region) o.region = Grid();
  return PageModel(o, {"rt/asparagus/ground_image", "rt/asparagus/tracks"});
}

const TimeNs kStamp = FromSeconds(100);

TEST(PageModel, OverlaysInTheImagesPixelsOfItsInstant) {
  PageModel m = Model();
  m.OnImage(kStamp + FromSeconds(0.01), kStamp, cv::Mat(300, 400, CV_8UC1, cv::Scalar(7)));
  HypothesisArray h;
  h.trigger_stamp_ns = kStamp;
  h.hypotheses.resize(1);
  h.hypotheses[0].base_rig = {0.15, -0.1};
  m.OnHypotheses(kStamp + FromSeconds(0.02), h);
  HypothesisArray later = h;  // a later instant's hypotheses are not the image's
  later.trigger_stamp_ns = kStamp + FromSeconds(0.1);
  later.hypotheses[0].base_rig = {0.3, 0};
  m.OnHypotheses(kStamp + FromSeconds(0.12), later);
  TrackArray tracks;
  tracks.trigger_stamp_ns = kStamp;
  tracks.T_field_rig = Pose3::Identity();
  tracks.T_field_rig.translation() = Eigen::Vector3d(2, 0, 0);
  Track t;
  t.id = 9;
  t.state = TrackState::kDecided;
  t.decision = Decision::kHarvest;
  t.base_rig = {0.2, 0.0};
  t.base_covariance_m2 = Eigen::Vector2d(4e-6, 1e-6).asDiagonal();  // sigma 2 mm along x, 1 mm along y
  t.stem_length_m = 0.2234;
  t.stem_length_variance_m2 = 9e-6;
  tracks.tracks = {t};
  m.OnTracks(kStamp + FromSeconds(0.03), tracks);
  HarvestTarget target;
  target.trigger_stamp_ns = kStamp;
  target.track_id = 9;
  target.decision = Decision::kHarvest;
  target.cut_point_field = {2.25, 0.05, 0.02};  // rig (0.25, 0.05): pixel (150, 250)
  m.OnTarget(kStamp + FromSeconds(0.04), target);

  const json s = json::parse(m.StateJson(kStamp + FromSeconds(0.5)));
  EXPECT_EQ(s["image"]["id"], 1);
  EXPECT_EQ(s["image"]["width"], 400);
  EXPECT_FALSE(s["image"].contains("overlay_problem"));
  EXPECT_EQ(s["overlay"]["hypotheses"], json::parse("[[50.0, 100.0]]"));
  ASSERT_EQ(s["overlay"]["tracks"].size(), 1u);
  EXPECT_EQ(s["overlay"]["tracks"][0]["px"], json::parse("[100.0, 200.0]"));
  EXPECT_DOUBLE_EQ(s["overlay"]["tracks"][0]["ellipse"]["a"], 6.0);  // 3 sigma, pixels
  EXPECT_DOUBLE_EQ(s["overlay"]["tracks"][0]["ellipse"]["b"], 3.0);
  EXPECT_EQ(s["overlay"]["targets"][0]["px"], json::parse("[150.0, 250.0]"));
  ASSERT_EQ(s["tracks"].size(), 1u);
  EXPECT_EQ(s["tracks"][0]["id"], 9);
  EXPECT_EQ(s["tracks"][0]["decision"], "harvest");
  EXPECT_EQ(s["tracks"][0]["state"], "decided");
  EXPECT_DOUBLE_EQ(s["tracks"][0]["stem_length_mm"], 223.4);
  EXPECT_DOUBLE_EQ(s["tracks"][0]["stem_sigma_mm"], 3.0);
  EXPECT_EQ(s["targets"][0]["track_id"], 9);
  EXPECT_DOUBLE_EQ(s["latency"]["trigger_to_hypotheses_ms"][0][1], 20.0);
  EXPECT_DOUBLE_EQ(s["latency"]["trigger_to_targets_ms"][0][1], 40.0);
  EXPECT_DOUBLE_EQ(s["latency"]["trigger_to_targets_ms"][0][0], -0.46);  // seconds before now
}

TEST(PageModel, SaysWhyOverlaysAreNotDrawn) {
  PageModel none = Model(false);
  none.OnImage(kStamp, kStamp, cv::Mat(300, 400, CV_8UC1));
  EXPECT_EQ(json::parse(none.StateJson(kStamp))["image"]["overlay_problem"], "no rig given (--rig): overlays not drawn");
  PageModel other = Model();
  other.OnImage(kStamp, kStamp, cv::Mat(30, 40, CV_8UC1));
  EXPECT_EQ(json::parse(other.StateJson(kStamp))["image"]["overlay_problem"],
            "the image is 40x30, the rig's ground region 400x300: overlays not drawn");
  EXPECT_TRUE(json::parse(Model().StateJson(kStamp))["image"].is_null());
}

TEST(PageModel, TopicsAndNodesInTheState) {
  PageModel m = Model();
  m.topics().SetWriters("rt/asparagus/ground_image", 1);
  m.topics().OnMalformed(kStamp, "rt/asparagus/ground_image", "cut short");
  StatusReport r;
  r.name = "fusion_node";
  m.nodes().OnStatus(kStamp, r, WriterGuid{1});
  const json s = json::parse(m.StateJson(kStamp + FromSeconds(5)));
  EXPECT_EQ(s["topics"][0]["state"], "malformed: 1 of 1 samples did not decode (last: cut short)");
  EXPECT_EQ(s["topics"][1]["state"], "no writer");
  EXPECT_EQ(s["nodes"][0]["name"], "fusion_node");
  EXPECT_EQ(s["nodes"][0]["state"], "STALE");
}

TEST(PageModel, LatencyKeepsTheWorstOfEachBinWithinTheWindow) {
  PageModel m = Model();
  HarvestTarget t;
  for (int i = 0; i < 3; ++i) {
    t.trigger_stamp_ns = kStamp;
    m.OnTarget(kStamp + FromSeconds(0.01 * (i + 1)), t);  // one 0.2 s bin: 10, 20, 30 ms
  }
  t.trigger_stamp_ns = kStamp + FromSeconds(70);
  m.OnTarget(kStamp + FromSeconds(70.005), t);  // a minute later: the first bin left the window
  const json s = json::parse(m.StateJson(kStamp + FromSeconds(70.005)));
  EXPECT_EQ(s["latency"]["trigger_to_targets_ms"], json::parse("[[0.0, 5.0]]"));
  EXPECT_EQ(s["targets_received"], 4);
}

}  // namespace
}  // namespace asparagus::monitoring
