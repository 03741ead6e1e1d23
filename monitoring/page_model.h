// What the web page shows, kept up to date from the topics: the latest ground image with the
// hypotheses, tracks and targets of its instant in its pixels, the tracks and decisions as a table,
// every node's state and rates (NodeTable), every topic's health (TopicHealth), and the latency from
// the trigger to the hypotheses and to the targets over the last minute. StateJson() is what the page
// polls (monitoring/README.md gives its fields). Pure: the caller passes wall-clock times (the
// latencies are reception time - trigger stamp, both wall clock in realtime pacing). Not
// thread-safe: the bridge guards it.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "common/harvest_target.h"
#include "common/hypothesis.h"
#include "common/track.h"
#include "monitoring/node_table.h"
#include "monitoring/topic_health.h"

namespace asparagus::monitoring {

struct PageOptions {
  // The rig's ground region, which the fused ground image samples: maps rig points to its pixels.
  // Without it the page shows the image and the tables, no overlays.
  std::optional<GroundGrid> region;
  size_t targets_kept = 40;       // rows of the decisions table
  size_t instants_kept = 32;      // hypotheses and tracks kept by instant, to match the image's
  double latency_window_s = 60;   // span of the latency plot
  NodeTableOptions nodes;
};

class PageModel {
 public:
  PageModel(PageOptions options, std::vector<std::string> topics);

  // A mono8 image (CV_8UC1; shared, not copied: the caller hands over a Mat it no longer writes).
  void OnImage(TimeNs now, TimeNs stamp_ns, cv::Mat image);
  void OnHypotheses(TimeNs now, const HypothesisArray& hypotheses);
  void OnTracks(TimeNs now, const TrackArray& tracks);
  void OnTarget(TimeNs now, const HarvestTarget& target);

  NodeTable& nodes() { return nodes_; }
  TopicHealth& topics() { return topics_; }

  std::string StateJson(TimeNs now) const;
  // The latest image and its number (from 1), nullopt before the first.
  std::optional<std::pair<uint64_t, cv::Mat>> LatestImage() const;

 private:
  struct TimedValue {
    TimeNs at;
    double value;
  };
  void AddLatency(std::deque<TimedValue>& series, TimeNs now, TimeNs stamp);
  std::string ImageJson(TimeNs now) const;
  std::string OverlayJson() const;

  PageOptions options_;
  NodeTable nodes_;
  TopicHealth topics_;
  cv::Mat image_;
  uint64_t image_id_ = 0;
  TimeNs image_stamp_ = 0, image_received_ = 0;
  std::map<TimeNs, HypothesisArray> hypotheses_;  // by instant
  std::map<TimeNs, TrackArray> tracks_;           // by instant
  std::deque<std::pair<TimeNs, HarvestTarget>> targets_;  // (received, target), newest last
  uint64_t targets_received_ = 0;
  std::deque<TimedValue> to_hypotheses_ms_, to_targets_ms_;
};

}  // namespace asparagus::monitoring
