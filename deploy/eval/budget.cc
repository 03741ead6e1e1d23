#include "deploy/eval/budget.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"

namespace asparagus::eval {
namespace {

constexpr double kDeg = M_PI / 180;

bool Standing(const sim::truth::Object& o) {
  return o.harvest_class() == sim::truth::HARVEST || o.harvest_class() == sim::truth::DISCARD ||
         o.harvest_class() == sim::truth::LEAVE;
}

Eigen::Vector3d Vec(const config::Vector3& v) { return {v.x(), v.y(), v.z()}; }

// What the truth says about the objects of one run, and the cause of an error on one of them.
class Attribution {
 public:
  Attribution(const sim::truth::Truth& truth, const Options& options, const BudgetOptions& budget, int64_t first_frame,
              int64_t last_frame)
      : truth_(truth), options_(options), budget_(budget), first_(first_frame), last_(last_frame) {
    for (const auto& f : truth.frame()) T_field_rig_[f.frame_index()] = ToPose(f.t_field_rig());
    for (int i = 0; i < truth.object_size(); ++i) index_[truth.object(i).id()] = i;
    x_min_ = options.region.origin_x_m;
    x_max_ = x_min_ + options.region.resolution_m_per_px * options.region.width_px;
    y_min_ = options.region.origin_y_m;
    y_max_ = y_min_ + options.region.resolution_m_per_px * options.region.height_px;
  }

  int Index(uint32_t object_id) const {
    auto it = index_.find(object_id);
    if (it == index_.end()) throw std::invalid_argument("the truth has no object " + std::to_string(object_id));
    return it->second;
  }
  const Pose3& Pose(int64_t frame) const {
    auto it = T_field_rig_.find(frame);
    if (it == T_field_rig_.end()) throw std::invalid_argument("the truth has no frame " + std::to_string(frame));
    return it->second;
  }

  // `wrong_class`: a standing class other than the truth's was decided. `frame`: the frame of the
  // target concerned, -1 for a spear that got none.
  Cause Of(int i, bool wrong_class, int64_t frame) const {
    const auto& o = truth_.object(i);
    const double lean_deg = o.lean_rad() / kDeg;
    if (!Standing(o)) return Cause::kNotStanding;
    if (wrong_class && !FarFromBoundary(o, options_)) return Cause::kBoundary;
    if (o.clump_id() != 0 || HasNeighbour(i)) return Cause::kNeighbour;
    if (lean_deg > budget_.strong_lean_deg) return Cause::kStrongLean;
    if (lean_deg >= budget_.lean_deg) return Cause::kLean;
    if (ArmAlwaysCut(o, frame)) return Cause::kEdgeOfSight;
    const double tilt = frame >= 0 ? TiltDeg(frame) : MedianTiltInRegion(o);
    if (tilt > budget_.bump_tilt_deg) return Cause::kBump;
    return Cause::kOther;
  }

 private:
  bool HasNeighbour(int i) const {
    const auto& b = truth_.object(i).base_field_m();
    for (int j = 0; j < truth_.object_size(); ++j) {
      const auto& o = truth_.object(j);
      if (j == i || !Standing(o)) continue;
      if (std::hypot(o.base_field_m().x() - b.x(), o.base_field_m().y() - b.y()) <= budget_.neighbour_radius_m) return true;
    }
    return false;
  }
  // Within the region grown by `margin_m` on every side.
  bool Inside(const Eigen::Vector3d& p_rig, double margin_m = 0) const {
    return p_rig.x() >= x_min_ - margin_m && p_rig.x() <= x_max_ + margin_m && p_rig.y() >= y_min_ - margin_m &&
           p_rig.y() <= y_max_ + margin_m;
  }
  // Whether every frame that showed the base in the region, up to `frame` (-1: the whole run), had
  // every camera's arm of the spear end beyond the tiles (the region and its tile margin): the
  // system never saw a whole arm before it decided. An arm ends at the tip's shadow from its
  // camera on the rig's ground (z = 0); a tip at or above a camera casts none on the ground.
  bool ArmAlwaysCut(const sim::truth::Object& o, int64_t frame) const {
    bool seen = false;
    for (int64_t f = first_; f <= (frame >= 0 ? frame : last_); ++f) {
      const Pose3 rig_field = Pose(f).inverse();
      if (!Inside(rig_field * Vec(o.base_field_m()))) continue;
      if (AnArmEndsInATile(rig_field * Vec(o.tip_field_m()))) return false;
      seen = true;
    }
    return seen;
  }
  bool AnArmEndsInATile(const Eigen::Vector3d& tip_rig) const {
    const double m = options_.tile_margin_m;
    if (options_.camera_positions_rig.empty()) return Inside(tip_rig, m);
    for (const Eigen::Vector3d& c : options_.camera_positions_rig) {
      if (tip_rig.z() >= c.z()) continue;
      if (Inside(c + (tip_rig - c) * (c.z() / (c.z() - tip_rig.z())), m)) return true;
    }
    return false;
  }
  double TiltDeg(int64_t frame) const {
    return std::acos(std::clamp(Pose(frame).linear()(2, 2), -1.0, 1.0)) / kDeg;
  }
  double MedianTiltInRegion(const sim::truth::Object& o) const {
    std::vector<double> tilts;
    for (int64_t f = first_; f <= last_; ++f) {
      if (Inside(Pose(f).inverse() * Vec(o.base_field_m()))) tilts.push_back(TiltDeg(f));
    }
    if (tilts.empty()) return 0;
    std::nth_element(tilts.begin(), tilts.begin() + tilts.size() / 2, tilts.end());
    return tilts[tilts.size() / 2];
  }

  const sim::truth::Truth& truth_;
  const Options& options_;
  const BudgetOptions& budget_;
  int64_t first_, last_;
  std::map<int64_t, Pose3> T_field_rig_;
  std::map<uint32_t, int> index_;
  double x_min_, x_max_, y_min_, y_max_;
};

void Note(Budget* budget, Cause cause, uint32_t object, const std::string& what) {
  budget->errors.push_back({budget->runs, object, what, cause});
}

// The targets matched again as Evaluate matches them: the frame of each object's first target
// (-1 none), and a cause for every duplicate, every target on no object and every first target on
// an object that is not a standing spear.
std::vector<int64_t> MatchTargets(const sim::truth::Truth& truth, const std::vector<Target>& targets,
                                  const Options& options, const BudgetOptions& budget_options,
                                  const Evaluation& evaluation, const Attribution& a, Budget* budget) {
  std::vector<int> decided(truth.object_size(), 0);
  std::vector<int64_t> first_frame(truth.object_size(), -1);
  int duplicates = 0, off = 0;
  for (const Target& t : targets) {
    const Eigen::Vector3d cut_field = a.Pose(t.frame_index) * t.cut_point_rig;
    const int i = NearestBase(truth, cut_field, options.match_radius_m);
    if (i < 0) {
      ++off;
      const int near = NearestBase(truth, cut_field, budget_options.off_object_radius_m);
      const Cause cause = near < 0 ? Cause::kOther : a.Of(near, false, t.frame_index);
      ++budget->rows[static_cast<int>(cause)].extra_targets;
      Note(budget, cause, near < 0 ? 0 : truth.object(near).id(), "target on no object, frame " + std::to_string(t.frame_index));
    } else if (decided[i] != 0) {
      ++duplicates;
      const Cause cause = a.Of(i, false, t.frame_index);
      ++budget->rows[static_cast<int>(cause)].extra_targets;
      Note(budget, cause, truth.object(i).id(), "duplicate, frame " + std::to_string(t.frame_index));
    } else {
      decided[i] = t.decision;
      first_frame[i] = t.frame_index;
      // A target on a lying spear or weed is a wrong decision whether the object crossed or not.
      if (!Standing(truth.object(i))) {
        ++budget->rows[static_cast<int>(Cause::kNotStanding)].decisions;
        Note(budget, Cause::kNotStanding, truth.object(i).id(), "target on a lying object");
      }
    }
  }
  if (duplicates != evaluation.duplicate_targets() || off != evaluation.unmatched_targets()) {
    throw std::invalid_argument("the targets give " + std::to_string(duplicates) + " duplicates and " +
                                std::to_string(off) + " targets on no object against this truth, the evaluation " +
                                std::to_string(evaluation.duplicate_targets()) + " and " +
                                std::to_string(evaluation.unmatched_targets()));
  }
  return first_frame;
}

}  // namespace

const char* CauseName(Cause cause) {
  switch (cause) {
    case Cause::kNotStanding: return "not a standing spear (lying spear, weed, fern, hose)";
    case Cause::kBoundary: return "near a harvest window limit";
    case Cause::kNeighbour: return "clump / neighbour (merge, occlusion)";
    case Cause::kStrongLean: return "lean > 10 deg";
    case Cause::kLean: return "lean 5-10 deg";
    case Cause::kEdgeOfSight: return "arm cut by the edge of sight";
    case Cause::kBump: return "rig bump";
    case Cause::kOther: return "other (map miss, association)";
  }
  return "?";
}

void AddRun(const Evaluation& e, const sim::truth::Truth& truth, const std::vector<Target>& targets,
            const Options& options, const BudgetOptions& budget_options, Budget* budget) {
  const Attribution a(truth, options, budget_options, e.first_frame(), e.last_frame());
  const std::vector<int64_t> first_frame = MatchTargets(truth, targets, options, budget_options, e, a, budget);
  for (const CrossedObject& x : e.crossed()) {
    const int i = a.Index(x.object());
    // Exposure: the cause a wrong class of this object would be blamed for.
    ++budget->rows[static_cast<int>(a.Of(i, true, -1))].crossing;
    if (x.decision() == x.truth() || x.truth() == "never") continue;  // never: counted with the targets
    const bool wrong_class = x.decision() != "none";
    const Cause cause = a.Of(i, wrong_class, first_frame[i]);
    ++budget->rows[static_cast<int>(cause)].decisions;
    Note(budget, cause, x.object(), x.truth() + " decided " + x.decision());
  }
  for (const Match& m : e.matches()) {
    const int i = a.Index(m.object());
    const double error = m.stem_length_m() - m.length_m();
    ++budget->matches;
    if (std::abs(error) <= budget_options.length_error_m) {
      ++budget->small_lengths;
      budget->small_length_sq_m2 += error * error;
      continue;
    }
    const Cause cause = a.Of(i, false, first_frame[i]);
    BudgetRow& row = budget->rows[static_cast<int>(cause)];
    char what[64];
    std::snprintf(what, sizeof what, "stem length %+.1f mm", 1e3 * error);
    Note(budget, cause, m.object(), what);
    ++row.lengths;
    row.length_sq_m2 += error * error;
  }
  ++budget->runs;
}

std::string BudgetTable(const Budget& b, const BudgetOptions& options) {
  BudgetRow total;
  for (const BudgetRow& r : b.rows) {
    total.crossing += r.crossing;
    total.decisions += r.decisions;
    total.extra_targets += r.extra_targets;
    total.lengths += r.lengths;
    total.length_sq_m2 += r.length_sq_m2;
  }
  auto rmse_mm = [&](double sq) { return b.matches == 0 ? 0.0 : 1e3 * std::sqrt(sq / b.matches); };
  std::ostringstream s;
  char line[320];
  std::snprintf(line, sizeof line,
                "| cause | count | share | objects crossing | decisions wrong or missed | duplicates / on no object | stem length errors "
                "> %.0f mm | stem length RMSE contributed |\n|---|---|---|---|---|---|---|---|\n",
                1e3 * options.length_error_m);
  s << line;
  auto print = [&](const char* name, const BudgetRow& r) {
    std::snprintf(line, sizeof line, "| %s | %d | %.1f %% | %d | %d | %d | %d | %.1f mm |\n", name, r.count(),
                  total.count() == 0 ? 0.0 : 100.0 * r.count() / total.count(), r.crossing, r.decisions, r.extra_targets,
                  r.lengths, rmse_mm(r.length_sq_m2));
    s << line;
  };
  for (int c = 0; c < kCauses; ++c) print(CauseName(static_cast<Cause>(c)), b.rows[c]);
  print("**total**", total);
  std::snprintf(line, sizeof line,
                "\n%d run(s), %d matched targets: stem length RMSE %.1f mm, of which errors within %.0f mm (%d, not "
                "attributed) contribute %.1f mm; contributions add in squares.\n",
                b.runs, b.matches, rmse_mm(total.length_sq_m2 + b.small_length_sq_m2), 1e3 * options.length_error_m,
                b.small_lengths, rmse_mm(b.small_length_sq_m2));
  s << line;
  return s.str();
}

std::string ErrorList(const Budget& b) {
  std::ostringstream s;
  s << "| run | object | error | cause |\n|---|---|---|---|\n";
  for (const BudgetError& e : b.errors) {
    s << "| " << e.run << " | " << (e.object == 0 ? std::string("-") : std::to_string(e.object)) << " | " << e.what
      << " | " << CauseName(e.cause) << " |\n";
  }
  return s.str();
}

}  // namespace asparagus::eval
