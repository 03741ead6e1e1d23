#include "monitoring/page_model.h"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace asparagus::monitoring {
namespace {

using nlohmann::json;

const char* DecisionName(Decision d) {
  switch (d) {
    case Decision::kHarvest: return "harvest";
    case Decision::kDiscard: return "discard";
    case Decision::kLeave: return "leave";
    default: return "none";
  }
}

const char* TrackStateName(TrackState s) {
  switch (s) {
    case TrackState::kConfirmed: return "confirmed";
    case TrackState::kDecided: return "decided";
    default: return "tentative";
  }
}

double Round(double v, double step) { return std::round(v / step) * step; }

// The 3-sigma ellipse of a covariance (m^2) in pixels of `grid`: semi-axes and the major axis's angle.
json Ellipse(const Eigen::Matrix2d& covariance_m2, const GroundGrid& grid) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(covariance_m2);
  const Eigen::Vector2d sd = es.eigenvalues().cwiseMax(0).cwiseSqrt() * 3 / grid.resolution_m_per_px;
  const Eigen::Vector2d major = es.eigenvectors().col(1);
  return {{"a", Round(sd(1), 0.1)}, {"b", Round(sd(0), 0.1)}, {"angle", Round(std::atan2(major.y(), major.x()), 0.001)}};
}

json Pixel(const GroundGrid& grid, const Eigen::Vector2d& p_rig) {
  const Eigen::Vector2d px = grid.ToPixel(p_rig);
  return json::array({Round(px.x(), 0.1), Round(px.y(), 0.1)});
}

json NodeJson(const NodeView& n) {
  json rates = json::object(), drops = json::object(), latencies = json::array();
  for (const auto& [k, v] : n.rates) rates[k] = v;
  for (const auto& [k, v] : n.drops) drops[k] = v;
  for (const LatencyFigure& l : n.latencies) latencies.push_back({{"name", l.name}, {"p50", l.p50}, {"p99", l.p99}, {"max", l.max}});
  json node = {{"name", n.name},           {"state", ToString(n.state)},   {"message", n.message},
               {"hardware_id", n.hardware_id}, {"age_s", Round(n.report_age_s, 0.01)},
               {"diagnostics_hz", Round(n.diagnostics_hz, 0.01)}, {"rates", rates}, {"drops", drops},
               {"latencies", latencies}};
  node["instants_hz"] = n.instants_hz ? json(Round(*n.instants_hz, 0.1)) : json(nullptr);
  if (n.progress) node["progress"] = {{"inputs", n.progress->inputs}, {"outputs", n.progress->outputs}};
  return node;
}

json TrackRow(const Track& t) {
  return {{"id", t.id},
          {"state", TrackStateName(t.state)},
          {"decision", DecisionName(t.decision)},
          {"x_rig_m", Round(t.base_rig.x(), 0.0001)},
          {"y_rig_m", Round(t.base_rig.y(), 0.0001)},
          {"stem_length_mm", Round(t.stem_length_m * 1e3, 0.1)},
          {"stem_sigma_mm", Round(std::sqrt(std::max(0.0, t.stem_length_variance_m2)) * 1e3, 0.1)},
          {"associated_frames", t.associated_frames},
          {"missed_frames", t.missed_frames}};
}

}  // namespace

PageModel::PageModel(PageOptions options, std::vector<std::string> topics)
    : options_(options), nodes_(options.nodes), topics_(std::move(topics)) {}

void PageModel::OnImage(TimeNs now, TimeNs stamp_ns, cv::Mat image) {
  image_ = std::move(image);
  ++image_id_;
  image_stamp_ = stamp_ns;
  image_received_ = now;
}

// One point per bin of the plot (the window / kLatencyBins), the worst of the bin.
void PageModel::AddLatency(std::deque<TimedValue>& series, TimeNs now, TimeNs stamp) {
  constexpr double kLatencyBins = 300;
  const double ms = ToSeconds(now - stamp) * 1e3;
  const TimeNs bin = FromSeconds(options_.latency_window_s / kLatencyBins);
  if (!series.empty() && now / bin == series.back().at / bin) {
    series.back().value = std::max(series.back().value, ms);
  } else {
    series.push_back({now, ms});
  }
  while (!series.empty() && series.front().at < now - FromSeconds(options_.latency_window_s)) series.pop_front();
}

void PageModel::OnHypotheses(TimeNs now, const HypothesisArray& hypotheses) {
  AddLatency(to_hypotheses_ms_, now, hypotheses.trigger_stamp_ns);
  hypotheses_[hypotheses.trigger_stamp_ns] = hypotheses;
  while (hypotheses_.size() > options_.instants_kept) hypotheses_.erase(hypotheses_.begin());
}

void PageModel::OnTracks(TimeNs, const TrackArray& tracks) {
  tracks_[tracks.trigger_stamp_ns] = tracks;
  while (tracks_.size() > options_.instants_kept) tracks_.erase(tracks_.begin());
}

void PageModel::OnTarget(TimeNs now, const HarvestTarget& target) {
  AddLatency(to_targets_ms_, now, target.trigger_stamp_ns);
  targets_.emplace_back(now, target);
  ++targets_received_;
  while (targets_.size() > options_.targets_kept) targets_.pop_front();
}

std::optional<std::pair<uint64_t, cv::Mat>> PageModel::LatestImage() const {
  if (image_id_ == 0) return std::nullopt;
  return std::make_pair(image_id_, image_);
}

std::string PageModel::ImageJson(TimeNs now) const {
  if (image_id_ == 0) return "null";
  json image = {{"id", image_id_}, {"width", image_.cols}, {"height", image_.rows},
                {"stamp_ns", image_stamp_}, {"age_s", Round(ToSeconds(now - image_received_), 0.01)}};
  if (!options_.region) {
    image["overlay_problem"] = "no rig given (--rig): overlays not drawn";
  } else if (options_.region->width_px != image_.cols || options_.region->height_px != image_.rows) {
    image["overlay_problem"] = "the image is " + std::to_string(image_.cols) + "x" + std::to_string(image_.rows) +
                               ", the rig's ground region " + std::to_string(options_.region->width_px) + "x" +
                               std::to_string(options_.region->height_px) + ": overlays not drawn";
  }
  return image.dump();
}

// Hypotheses and tracks of the image's instant (the newest before it when it has none), and the
// targets' cut points carried into that instant's rig frame through the tracker's T_field_rig.
std::string PageModel::OverlayJson() const {
  json overlay = {{"hypotheses", json::array()}, {"tracks", json::array()}, {"targets", json::array()}};
  if (!options_.region || image_id_ == 0) return overlay.dump();
  const GroundGrid& grid = *options_.region;
  auto at_or_before = [&](const auto& by_instant) {
    auto it = by_instant.upper_bound(image_stamp_);
    return it == by_instant.begin() ? by_instant.end() : std::prev(it);
  };
  if (auto h = at_or_before(hypotheses_); h != hypotheses_.end()) {
    for (const Hypothesis& x : h->second.hypotheses) overlay["hypotheses"].push_back(Pixel(grid, x.base_rig));
  }
  if (auto t = at_or_before(tracks_); t != tracks_.end()) {
    for (const Track& x : t->second.tracks) {
      overlay["tracks"].push_back({{"id", x.id}, {"px", Pixel(grid, x.base_rig)}, {"state", TrackStateName(x.state)},
                                   {"decision", DecisionName(x.decision)}, {"ellipse", Ellipse(x.base_covariance_m2, grid)}});
    }
    const Pose3 T_rig_field = t->second.T_field_rig.inverse();
    for (const auto& [received, target] : targets_) {
      const Eigen::Vector3d p_rig = T_rig_field * target.cut_point_field;
      if (!grid.Contains(p_rig.head<2>())) continue;
      overlay["targets"].push_back(
          {{"track_id", target.track_id}, {"px", Pixel(grid, p_rig.head<2>())}, {"decision", DecisionName(target.decision)}});
    }
  }
  return overlay.dump();
}

std::string PageModel::StateJson(TimeNs now) const {
  json state;
  state["now_ns"] = now;
  state["image"] = json::parse(ImageJson(now));
  state["overlay"] = json::parse(OverlayJson());
  json tracks = json::array();
  if (!tracks_.empty()) {
    for (const Track& t : tracks_.rbegin()->second.tracks) tracks.push_back(TrackRow(t));
    state["tracks_stamp_ns"] = tracks_.rbegin()->first;
  }
  state["tracks"] = tracks;
  json targets = json::array();
  for (auto it = targets_.rbegin(); it != targets_.rend(); ++it) {
    const HarvestTarget& t = it->second;
    targets.push_back({{"track_id", t.track_id}, {"decision", DecisionName(t.decision)},
                       {"stem_length_mm", Round(t.stem_length_m * 1e3, 0.1)},
                       {"stem_sigma_mm", Round(t.stem_length_sigma_m * 1e3, 0.1)}, {"uncertain", t.uncertain},
                       {"reachable", t.reachable}, {"age_s", Round(ToSeconds(now - it->first), 0.1)}});
  }
  state["targets"] = targets;
  state["targets_received"] = targets_received_;
  json nodes = json::array();
  for (const NodeView& n : nodes_.View(now)) nodes.push_back(NodeJson(n));
  state["nodes"] = nodes;
  json topics = json::array();
  for (const TopicView& t : topics_.View(now)) {
    topics.push_back({{"topic", t.topic}, {"writers", t.writers}, {"received", t.received}, {"malformed", t.malformed},
                      {"state", t.state}, {"last_sample_age_s", Round(t.last_sample_age_s, 0.01)}});
  }
  state["topics"] = topics;
  auto series = [&](const std::deque<TimedValue>& s) {
    json points = json::array();
    for (const TimedValue& v : s) points.push_back(json::array({Round(ToSeconds(v.at - now), 0.01), Round(v.value, 0.01)}));
    return points;
  };
  state["latency"] = {{"window_s", options_.latency_window_s},
                      {"trigger_to_hypotheses_ms", series(to_hypotheses_ms_)},
                      {"trigger_to_targets_ms", series(to_targets_ms_)}};
  return state.dump();
}

}  // namespace asparagus::monitoring
