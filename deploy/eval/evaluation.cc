#include "deploy/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"

namespace asparagus::eval {
namespace {

Class TruthClass(const sim::truth::Object& o) {
  switch (o.harvest_class()) {
    case sim::truth::HARVEST: return kHarvest;
    case sim::truth::DISCARD: return kDiscard;
    case sim::truth::LEAVE: return kLeave;
    default: return kNever;
  }
}

const char* kClassNames[] = {"harvest", "discard", "leave", "never"};
const char* kDecisionNames[] = {"harvest", "discard", "leave", "none"};

double Ratio(int a, int b) { return b == 0 ? 1.0 : static_cast<double>(a) / b; }

}  // namespace

double Result::Recall(Class c) const {
  int row = 0;
  for (int d = 0; d < 4; ++d) row += confusion[c][d];
  return Ratio(confusion[c][c], row);
}

double Result::Precision(Class c) const {
  int col = 0;
  for (int t = 0; t < 4; ++t) col += confusion[t][c];
  return Ratio(confusion[c][c], col);
}

double Result::HarvestRecall() const { return Recall(kHarvest); }
double Result::HarvestPrecision() const { return Precision(kHarvest); }

std::string Result::Table() const {
  std::ostringstream s;
  char line[256];
  s << "  truth \\ decision     harvest  discard    leave     none   recall precision\n";
  for (int t = 0; t < 4; ++t) {
    std::snprintf(line, sizeof line, "  %-18s %8d %8d %8d %8d", kClassNames[t], confusion[t][0], confusion[t][1],
                  confusion[t][2], confusion[t][3]);
    s << line;
    if (t < 3) {
      std::snprintf(line, sizeof line, "   %6.1f%%   %6.1f%%", 100 * Recall(static_cast<Class>(t)),
                    100 * Precision(static_cast<Class>(t)));
      s << line;
    }
    s << "\n";
  }
  std::vector<int> delays = decision_delay_frames;
  std::sort(delays.begin(), delays.end());
  auto q = [&](double p) { return delays.empty() ? 0 : delays[std::min(delays.size() - 1, static_cast<size_t>(p * delays.size()))]; };
  std::snprintf(line, sizeof line,
                "  expected spears %d (plus %d lying spears / weeds); targets %d, duplicates %d, off any object %d, "
                "on lying spears / weeds %d\n",
                expected_standing, expected_never, targets, duplicate_targets, unmatched_targets, targets_on_never);
  s << line;
  std::snprintf(line, sizeof line, "  decisions right for spears > 5 mm from a boundary: %d / %d (%.1f%%)\n",
                far_from_boundary_right, far_from_boundary, 100 * Ratio(far_from_boundary_right, far_from_boundary));
  s << line;
  std::snprintf(line, sizeof line, "  RMSE over %d matched targets: base %.2f mm, cut point %.2f mm, height %.2f mm\n",
                errors_counted, base_rmse_mm, cut_point_rmse_mm, height_rmse_mm);
  s << line;
  std::snprintf(line, sizeof line, "  decision delay (frames after entering the region): median %d, p90 %d, max %d\n",
                q(0.5), q(0.9), delays.empty() ? 0 : delays.back());
  s << line;
  return s.str();
}

std::string Result::Json() const {
  std::ostringstream s;
  s << "{\"confusion\": {";
  for (int t = 0; t < 4; ++t) {
    s << (t ? ", " : "") << "\"" << kClassNames[t] << "\": {";
    for (int d = 0; d < 4; ++d) s << (d ? ", " : "") << "\"" << kDecisionNames[d] << "\": " << confusion[t][d];
    s << "}";
  }
  s << "}, \"recall\": {\"harvest\": " << Recall(kHarvest) << ", \"discard\": " << Recall(kDiscard)
    << ", \"leave\": " << Recall(kLeave) << "}, \"precision\": {\"harvest\": " << Precision(kHarvest)
    << ", \"discard\": " << Precision(kDiscard) << ", \"leave\": " << Precision(kLeave) << "}"
    << ", \"expected_standing\": " << expected_standing << ", \"expected_never\": " << expected_never
    << ", \"targets\": " << targets << ", \"duplicate_targets\": " << duplicate_targets
    << ", \"unmatched_targets\": " << unmatched_targets << ", \"targets_on_never\": " << targets_on_never
    << ", \"far_from_boundary\": " << far_from_boundary << ", \"far_from_boundary_right\": " << far_from_boundary_right
    << ", \"base_rmse_mm\": " << base_rmse_mm << ", \"cut_point_rmse_mm\": " << cut_point_rmse_mm
    << ", \"height_rmse_mm\": " << height_rmse_mm << ", \"instants\": " << instants << ", \"triggers\": " << triggers
    << ", \"pacing\": \"" << pacing << "\", \"lockstep_stalls\": " << lockstep_stalls
    << ", \"decision_delay_frames\": [";
  for (size_t i = 0; i < decision_delay_frames.size(); ++i) s << (i ? ", " : "") << decision_delay_frames[i];
  s << "], \"matches\": [";
  for (size_t i = 0; i < matches.size(); ++i) {
    const Match& m = matches[i];
    s << (i ? ", " : "") << "{\"track\": " << m.track_id << ", \"object\": " << m.object_id
      << ", \"crossed\": " << (m.crossed ? "true" : "false") << ", \"decision\": \"" << kDecisionNames[m.decision >= 1 && m.decision <= 3 ? m.decision - 1 : 3]
      << "\", \"uncertain\": " << (m.uncertain ? "true" : "false") << ", \"length_m\": " << m.length_m
      << ", \"height_m\": " << m.height_m << ", \"base_error_mm\": " << 1e3 * m.base_error_m << "}";
  }
  s << "]}";
  return s.str();
}

Result Evaluate(const sim::truth::Truth& truth, const std::vector<Target>& targets, const Options& options,
                int64_t first_frame, int64_t last_frame) {
  std::map<int64_t, Pose3> T_field_rig;
  for (const auto& f : truth.frame()) T_field_rig[f.frame_index()] = ToPose(f.t_field_rig());
  auto pose = [&](int64_t frame) -> const Pose3& {
    auto it = T_field_rig.find(frame);
    if (it == T_field_rig.end()) throw std::invalid_argument("truth has no frame " + std::to_string(frame));
    return it->second;
  };
  const double x_min = options.region.origin_x_m;
  const double x_max = x_min + options.region.resolution_m_per_px * options.region.width_px;
  const double y_min = options.region.origin_y_m;
  const double y_max = y_min + options.region.resolution_m_per_px * options.region.height_px;

  // Which objects crossed the whole region in the processed frames (rig moves along +x, so a
  // base's rig x decreases), and the frame each entered it.
  struct Expected {
    bool crossed = false;
    int64_t entered = -1;
  };
  std::vector<Expected> expected(truth.object_size());
  for (int i = 0; i < truth.object_size(); ++i) {
    const auto& b = truth.object(i).base_field_m();
    const Eigen::Vector3d base(b.x(), b.y(), b.z());
    const Eigen::Vector3d first = pose(first_frame).inverse() * base;
    const Eigen::Vector3d last = pose(last_frame).inverse() * base;
    const bool inside_y = first.y() > y_min + options.view_margin_m && first.y() < y_max - options.view_margin_m;
    expected[i].crossed = inside_y && first.x() > x_max - options.view_margin_m && last.x() < x_min + options.view_margin_m;
    for (int64_t f = first_frame; f <= last_frame && expected[i].crossed; ++f) {
      if ((pose(f).inverse() * base).x() <= x_max) {
        expected[i].entered = f;
        break;
      }
    }
  }

  Result r;
  r.targets = static_cast<int>(targets.size());
  std::vector<int> decided(truth.object_size(), 0);  // decision 1..3 of the first target, 0 none
  double base_sq = 0, cut_sq = 0, height_sq = 0;
  for (const Target& t : targets) {
    const Eigen::Vector3d cut_field = pose(t.frame_index) * t.cut_point_rig;
    int best = -1;
    double best_d = options.match_radius_m;
    for (int i = 0; i < truth.object_size(); ++i) {
      const auto& b = truth.object(i).base_field_m();
      const double d = std::hypot(cut_field.x() - b.x(), cut_field.y() - b.y());
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    if (best < 0) {
      ++r.unmatched_targets;
      continue;
    }
    const auto& o = truth.object(best);
    if (TruthClass(o) == kNever) ++r.targets_on_never;
    if (decided[best] != 0) {
      ++r.duplicate_targets;
      continue;
    }
    decided[best] = t.decision;
    if (TruthClass(o) != kNever) {
      const auto& b = o.base_field_m();
      const double dz = cut_field.z() - (b.z() + options.cut_height_m);
      base_sq += best_d * best_d;
      cut_sq += best_d * best_d + dz * dz;
      height_sq += (t.height_m - o.length_m()) * (t.height_m - o.length_m());
      ++r.errors_counted;
      r.matches.push_back({t.track_id, o.id(), expected[best].crossed, t.decision, t.uncertain, o.length_m(), t.height_m, best_d});
      if (expected[best].entered >= 0) r.decision_delay_frames.push_back(static_cast<int>(t.frame_index - expected[best].entered));
    }
  }
  if (r.errors_counted > 0) {
    r.base_rmse_mm = 1e3 * std::sqrt(base_sq / r.errors_counted);
    r.cut_point_rmse_mm = 1e3 * std::sqrt(cut_sq / r.errors_counted);
    r.height_rmse_mm = 1e3 * std::sqrt(height_sq / r.errors_counted);
  }
  for (int i = 0; i < truth.object_size(); ++i) {
    if (!expected[i].crossed) continue;
    const auto& o = truth.object(i);
    const Class c = TruthClass(o);
    (c == kNever ? r.expected_never : r.expected_standing) += 1;
    const int column = decided[i] == 0 ? 3 : decided[i] - 1;
    r.confusion[c][column] += 1;
    if (c != kNever && std::abs(o.length_m() - options.harvest_min_m) > options.boundary_margin_m &&
        std::abs(o.length_m() - options.harvest_max_m) > options.boundary_margin_m) {
      ++r.far_from_boundary;
      if (column == c) ++r.far_from_boundary_right;
    }
  }
  return r;
}

}  // namespace asparagus::eval
