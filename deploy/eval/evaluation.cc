#include "deploy/eval/evaluation.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"

namespace asparagus::eval {
namespace {

enum Class { kHarvest = 0, kDiscard = 1, kLeave = 2, kNever = 3 };
const char* kClassNames[] = {"harvest", "discard", "leave", "never"};
const char* kDecisionNames[] = {"harvest", "discard", "leave", "none"};

Class TruthClass(const sim::truth::Object& o) {
  switch (o.harvest_class()) {
    case sim::truth::HARVEST: return kHarvest;
    case sim::truth::DISCARD: return kDiscard;
    case sim::truth::LEAVE: return kLeave;
    default: return kNever;
  }
}

// Column of a target's decision (1..3), 3 for none.
int Column(int decision) { return decision >= 1 && decision <= 3 ? decision - 1 : 3; }

double Ratio(int a, int b) { return b == 0 ? 1.0 : static_cast<double>(a) / b; }

Decisions* Row(Confusion* c, int truth) {
  switch (truth) {
    case kHarvest: return c->mutable_harvest();
    case kDiscard: return c->mutable_discard();
    case kLeave: return c->mutable_leave();
    default: return c->mutable_never();
  }
}
const Decisions& Row(const Confusion& c, int truth) {
  switch (truth) {
    case kHarvest: return c.harvest();
    case kDiscard: return c.discard();
    case kLeave: return c.leave();
    default: return c.never();
  }
}
int Cell(const Decisions& d, int column) {
  switch (column) {
    case 0: return d.harvest();
    case 1: return d.discard();
    case 2: return d.leave();
    default: return d.none();
  }
}
void Count(Decisions* d, int column) {
  switch (column) {
    case 0: d->set_harvest(d->harvest() + 1); break;
    case 1: d->set_discard(d->discard() + 1); break;
    case 2: d->set_leave(d->leave() + 1); break;
    default: d->set_none(d->none() + 1); break;
  }
}

// Recall and precision of each standing class from the confusion matrix.
void SetRates(Evaluation* e) {
  double recall[3], precision[3];
  for (int c = 0; c < 3; ++c) {
    int row = 0, column = 0;
    for (int d = 0; d < 4; ++d) row += Cell(Row(e->confusion(), c), d);
    for (int t = 0; t < 4; ++t) column += Cell(Row(e->confusion(), t), c);
    recall[c] = Ratio(Cell(Row(e->confusion(), c), c), row);
    precision[c] = Ratio(Cell(Row(e->confusion(), c), c), column);
  }
  e->mutable_recall()->set_harvest(recall[0]);
  e->mutable_recall()->set_discard(recall[1]);
  e->mutable_recall()->set_leave(recall[2]);
  e->mutable_precision()->set_harvest(precision[0]);
  e->mutable_precision()->set_discard(precision[1]);
  e->mutable_precision()->set_leave(precision[2]);
}

struct Crossing {
  bool crossed = false;
  int64_t entered = -1;  // the frame it entered the region
};

// Which objects crossed the whole region in the processed frames (the rig moves along +x, so a
// base's rig x decreases), and the frame each entered it.
template <class PoseOf>
std::vector<Crossing> Crossings(const sim::truth::Truth& truth, const Options& options, int64_t first_frame,
                                int64_t last_frame, const PoseOf& pose) {
  const double x_min = options.region.origin_x_m;
  const double x_max = x_min + options.region.resolution_m_per_px * options.region.width_px;
  const double y_min = options.region.origin_y_m;
  const double y_max = y_min + options.region.resolution_m_per_px * options.region.height_px;
  std::vector<Crossing> crossings(truth.object_size());
  for (int i = 0; i < truth.object_size(); ++i) {
    const auto& b = truth.object(i).base_field_m();
    const Eigen::Vector3d base(b.x(), b.y(), b.z());
    const Eigen::Vector3d first = pose(first_frame).inverse() * base;
    const Eigen::Vector3d last = pose(last_frame).inverse() * base;
    const bool inside_y = first.y() > y_min + options.view_margin_m && first.y() < y_max - options.view_margin_m;
    crossings[i].crossed = inside_y && first.x() > x_max - options.view_margin_m && last.x() < x_min + options.view_margin_m;
    for (int64_t f = first_frame; f <= last_frame && crossings[i].crossed; ++f) {
      if ((pose(f).inverse() * base).x() <= x_max) {
        crossings[i].entered = f;
        break;
      }
    }
  }
  return crossings;
}


}  // namespace

bool FarFromBoundary(const sim::truth::Object& o, const Options& options) {
  return std::abs(o.length_m() - options.harvest_min_m) > options.boundary_margin_m &&
         std::abs(o.length_m() - options.harvest_max_m) > options.boundary_margin_m;
}

Options RunOptions(const config::Rig& rig) {
  Options options;
  options.region = ToGroundGrid(rig.ground_region());
  options.cut_height_m = rig.cutter().cut_height_m();
  options.harvest_min_m = rig.harvest_window().min_height_m();
  options.harvest_max_m = rig.harvest_window().max_height_m();
  options.tile_margin_m = rig.ground_region().tile_margin_m();
  for (const config::Camera& c : rig.camera()) {
    const config::Vector3& t = c.t_rig_cam().translation_m();
    options.camera_positions_rig.emplace_back(t.x(), t.y(), t.z());
  }
  return options;
}

int NearestBase(const sim::truth::Truth& truth, const Eigen::Vector3d& point_field, double radius_m,
                double* distance_m) {
  int best = -1;
  double best_d = radius_m;
  for (int i = 0; i < truth.object_size(); ++i) {
    const auto& b = truth.object(i).base_field_m();
    const double d = std::hypot(point_field.x() - b.x(), point_field.y() - b.y());
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  if (distance_m != nullptr) *distance_m = best_d;
  return best;
}

Evaluation Evaluate(const sim::truth::Truth& truth, const std::vector<Target>& targets, const Options& options,
                    int64_t first_frame, int64_t last_frame) {
  std::map<int64_t, Pose3> T_field_rig;
  for (const auto& f : truth.frame()) T_field_rig[f.frame_index()] = ToPose(f.t_field_rig());
  auto pose = [&](int64_t frame) -> const Pose3& {
    auto it = T_field_rig.find(frame);
    if (it == T_field_rig.end()) throw std::invalid_argument("truth has no frame " + std::to_string(frame));
    return it->second;
  };
  const std::vector<Crossing> crossing = Crossings(truth, options, first_frame, last_frame, pose);

  Evaluation e;
  e.set_first_frame(static_cast<int32_t>(first_frame));
  e.set_last_frame(static_cast<int32_t>(last_frame));
  e.set_targets(static_cast<int32_t>(targets.size()));
  std::vector<int> decided(truth.object_size(), 0);  // decision 1..3 of the first target, 0 none
  double base_sq = 0, cut_sq = 0, length_sq = 0;
  for (const Target& t : targets) {
    const Eigen::Vector3d cut_field = pose(t.frame_index) * t.cut_point_rig;
    double best_d = 0;
    const int best = NearestBase(truth, cut_field, options.match_radius_m, &best_d);
    if (best < 0) {
      e.set_unmatched_targets(e.unmatched_targets() + 1);
      continue;
    }
    const auto& o = truth.object(best);
    if (TruthClass(o) == kNever) e.set_targets_on_never(e.targets_on_never() + 1);
    if (decided[best] != 0) {
      e.set_duplicate_targets(e.duplicate_targets() + 1);
      continue;
    }
    decided[best] = t.decision;
    if (TruthClass(o) == kNever) continue;
    const double dz = cut_field.z() - (o.base_field_m().z() + options.cut_height_m);
    base_sq += best_d * best_d;
    cut_sq += best_d * best_d + dz * dz;
    length_sq += (t.stem_length_m - o.length_m()) * (t.stem_length_m - o.length_m());
    e.set_errors_counted(e.errors_counted() + 1);
    Match* m = e.add_matches();
    m->set_track(t.track_id);
    m->set_object(o.id());
    m->set_crossed(crossing[best].crossed);
    m->set_decision(kDecisionNames[Column(t.decision)]);
    m->set_uncertain(t.uncertain);
    m->set_length_m(o.length_m());
    m->set_stem_length_m(t.stem_length_m);
    m->set_base_error_mm(1e3 * best_d);
    m->set_cut_error_mm(1e3 * std::sqrt(best_d * best_d + dz * dz));
    m->set_delay_frames(crossing[best].entered >= 0 ? static_cast<int32_t>(t.frame_index - crossing[best].entered) : -1);
    if (crossing[best].entered >= 0) e.add_decision_delay_frames(m->delay_frames());
  }
  if (e.errors_counted() > 0) {
    e.set_base_rmse_mm(1e3 * std::sqrt(base_sq / e.errors_counted()));
    e.set_cut_point_rmse_mm(1e3 * std::sqrt(cut_sq / e.errors_counted()));
    e.set_stem_length_rmse_mm(1e3 * std::sqrt(length_sq / e.errors_counted()));
  }
  for (int i = 0; i < truth.object_size(); ++i) {
    if (!crossing[i].crossed) continue;
    const auto& o = truth.object(i);
    const Class c = TruthClass(o);
    if (c == kNever) {
      e.set_expected_never(e.expected_never() + 1);
    } else {
      e.set_expected_standing(e.expected_standing() + 1);
    }
    const int column = decided[i] == 0 ? 3 : decided[i] - 1;
    Count(Row(e.mutable_confusion(), c), column);
    CrossedObject* x = e.add_crossed();
    x->set_object(o.id());
    x->set_kind(sim::truth::ObjectKind_Name(o.kind()));
    x->set_truth(kClassNames[c]);
    x->set_decision(kDecisionNames[column]);
    x->set_length_m(o.length_m());
    x->set_lean_deg(o.lean_rad() * 180 / M_PI);
    x->set_clump(o.clump_id());
    x->set_far_from_boundary(c != kNever && FarFromBoundary(o, options));
    if (x->far_from_boundary()) {
      e.set_far_from_boundary(e.far_from_boundary() + 1);
      if (column == c) e.set_far_from_boundary_right(e.far_from_boundary_right() + 1);
    }
  }
  SetRates(&e);
  return e;
}

std::string Table(const Evaluation& e) {
  std::ostringstream s;
  char line[256];
  const PerClass* rates[2] = {&e.recall(), &e.precision()};
  auto rate = [&](int which, int c) { return c == 0 ? rates[which]->harvest() : c == 1 ? rates[which]->discard() : rates[which]->leave(); };
  s << "  truth \\ decision     harvest  discard    leave     none   recall precision\n";
  for (int t = 0; t < 4; ++t) {
    const Decisions& d = Row(e.confusion(), t);
    std::snprintf(line, sizeof line, "  %-18s %8d %8d %8d %8d", kClassNames[t], d.harvest(), d.discard(), d.leave(), d.none());
    s << line;
    if (t < 3) {
      std::snprintf(line, sizeof line, "   %6.1f%%   %6.1f%%", 100 * rate(0, t), 100 * rate(1, t));
      s << line;
    }
    s << "\n";
  }
  std::vector<int> delays(e.decision_delay_frames().begin(), e.decision_delay_frames().end());
  std::sort(delays.begin(), delays.end());
  auto q = [&](double p) { return delays.empty() ? 0 : delays[std::min(delays.size() - 1, static_cast<size_t>(p * delays.size()))]; };
  std::snprintf(line, sizeof line,
                "  expected spears %d (plus %d lying spears / weeds); targets %d, duplicates %d, off any object %d, "
                "on lying spears / weeds %d\n",
                e.expected_standing(), e.expected_never(), e.targets(), e.duplicate_targets(), e.unmatched_targets(),
                e.targets_on_never());
  s << line;
  std::snprintf(line, sizeof line, "  decisions right for spears > 5 mm from a boundary: %d / %d (%.1f%%)\n",
                e.far_from_boundary_right(), e.far_from_boundary(), 100 * Ratio(e.far_from_boundary_right(), e.far_from_boundary()));
  s << line;
  std::snprintf(line, sizeof line, "  RMSE over %d matched targets: base %.2f mm, cut point %.2f mm, stem length %.2f mm\n",
                e.errors_counted(), e.base_rmse_mm(), e.cut_point_rmse_mm(), e.stem_length_rmse_mm());
  s << line;
  std::snprintf(line, sizeof line, "  decision delay (frames after entering the region): median %d, p90 %d, max %d\n",
                q(0.5), q(0.9), delays.empty() ? 0 : delays.back());
  s << line;
  return s.str();
}

std::string ToJson(const Evaluation& e) {
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  o.add_whitespace = true;
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(e, &json, o).ok()) throw std::runtime_error("evaluation: cannot print JSON");
  return json;
}

Evaluation ReadEvaluation(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  Evaluation e;
  const auto status = google::protobuf::util::JsonStringToMessage(text.str(), &e);
  if (!status.ok()) throw std::runtime_error(path + ": not an evaluation: " + std::string(status.message()));
  return e;
}

std::string Incomplete(const Evaluation& e) {
  if (e.pacing() != "lockstep" || e.instants() >= e.triggers()) return "";
  return "a lockstep run cut short: " + std::to_string(e.instants()) + " of " + std::to_string(e.triggers()) +
         " instants reached the tracker";
}

void WriteTargets(const std::string& path, const std::vector<Target>& targets) {
  std::ofstream out(path);
  out << "track_id,decision,frame_index,cut_x_m,cut_y_m,cut_z_m,stem_length_m,uncertain,reachable\n";
  char line[256];
  for (const Target& t : targets) {
    std::snprintf(line, sizeof line, "%llu,%d,%lld,%.17g,%.17g,%.17g,%.17g,%d,%d\n",
                  static_cast<unsigned long long>(t.track_id), t.decision, static_cast<long long>(t.frame_index),
                  t.cut_point_rig.x(), t.cut_point_rig.y(), t.cut_point_rig.z(), t.stem_length_m, t.uncertain ? 1 : 0,
                  t.reachable ? 1 : 0);
    out << line;
  }
  if (!out) throw std::runtime_error("cannot write " + path);
}

std::vector<Target> ReadTargets(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::string line;
  std::getline(in, line);  // header
  std::vector<Target> targets;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    Target t;
    unsigned long long id = 0;
    long long frame = 0;
    int uncertain = 0, reachable = 0;
    if (std::sscanf(line.c_str(), "%llu,%d,%lld,%lf,%lf,%lf,%lf,%d,%d", &id, &t.decision, &frame, &t.cut_point_rig.x(),
                    &t.cut_point_rig.y(), &t.cut_point_rig.z(), &t.stem_length_m, &uncertain, &reachable) != 9) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": not a target row");
    }
    t.track_id = id;
    t.frame_index = frame;
    t.uncertain = uncertain != 0;
    t.reachable = reachable != 0;
    targets.push_back(t);
  }
  return targets;
}

}  // namespace asparagus::eval
