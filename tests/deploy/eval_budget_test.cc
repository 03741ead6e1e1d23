// The error budget (deploy/eval/budget.h) on a hand-made run whose every error has a known cause,
// and eval_budget's answers to bad input.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "deploy/eval/budget.h"
#include "tests/support/test_support.h"

namespace asparagus::eval {
namespace {

constexpr int kFrames = 41;          // the rig at x = 0.1 m * frame, frame 10 tilted by kBumpDeg
constexpr double kBumpDeg = 1.0;
constexpr double kDeg = M_PI / 180;

void Set(config::Vector3* v, const Eigen::Vector3d& p) {
  v->set_x(p.x());
  v->set_y(p.y());
  v->set_z(p.z());
}

Pose3 RigPose(int frame) {
  Pose3 T = Pose3::Identity();
  T.translation() = Eigen::Vector3d(0.1 * frame, 0, 0);
  if (frame == 10) T.linear() = Eigen::AngleAxisd(kBumpDeg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T;
}

// A standing spear (or, with `klass` NEVER, a lying one) at (x, y) of the field.
void AddObject(sim::truth::Truth* truth, uint32_t id, double x, double y, double length, double lean_deg,
               sim::truth::HarvestClass klass, double azimuth = 0) {
  auto* o = truth->add_object();
  o->set_id(id);
  o->set_kind(klass == sim::truth::NEVER ? sim::truth::LYING_SPEAR : sim::truth::UPRIGHT_SPEAR);
  o->set_harvest_class(klass);
  o->set_length_m(length);
  o->set_lean_rad(lean_deg * kDeg);
  o->set_lean_azimuth_rad(azimuth);
  const Eigen::Vector3d base(x, y, 0);
  const double s = std::sin(lean_deg * kDeg);
  Set(o->mutable_base_field_m(), base);
  Set(o->mutable_tip_field_m(),
      base + length * Eigen::Vector3d(s * std::cos(azimuth), s * std::sin(azimuth), std::cos(lean_deg * kDeg)));
}

// The cause of each object's error is in its comment.
sim::truth::Truth MakeTruth() {
  using sim::truth::DISCARD;
  using sim::truth::HARVEST;
  using sim::truth::LEAVE;
  sim::truth::Truth truth;
  AddObject(&truth, 1, 1.0, 0, 0.203, 1, HARVEST);   // decided leave: near a limit
  AddObject(&truth, 2, 1.1, 0, 0.203, 1, HARVEST);   // missed: not the limit (no class decided): other
  AddObject(&truth, 3, 1.2, 0, 0.22, 1, HARVEST);    // missed: id 4 is 3 cm away
  AddObject(&truth, 4, 1.2, 0.03, 0.22, 1, HARVEST);  // right, and a duplicate on it: neighbour
  AddObject(&truth, 5, 1.3, 0, 0.22, 15, HARVEST);   // decided discard, length 3 cm long: lean > 10
  AddObject(&truth, 6, 1.4, 0, 0.22, 7, HARVEST);    // missed, and a target 3 cm off it: lean 5-10
  AddObject(&truth, 7, 1.5, 0.39, 0.22, 3, HARVEST, M_PI / 2);  // missed, tip beyond y = 0.4: edge
  AddObject(&truth, 8, 1.6, 0, 0.30, 1, DISCARD);    // decided leave at the tilted frame 10: bump
  AddObject(&truth, 9, 1.7, 0, 0.15, 1, LEAVE);      // missed: other
  AddObject(&truth, 10, 1.8, 0, 0.22, 90, sim::truth::NEVER);  // a lying spear decided harvest
  AddObject(&truth, 11, 1.9, 0, 0.22, 1, HARVEST);   // right, length 2 cm short: other
  // Leaning 4 deg forward (+x): at frame 20, its first in the region (base at rig x 0.49), the tip
  // is beyond x = 0.5; decided discard then: edge.
  AddObject(&truth, 12, 2.49, 0, 0.22, 4, HARVEST);
  for (int f = 0; f < kFrames; ++f) {
    auto* frame = truth.add_frame();
    frame->set_frame_index(f);
    const Pose3 T = RigPose(f);
    Set(frame->mutable_t_field_rig()->mutable_translation_m(), T.translation());
    const Eigen::Quaterniond q(T.linear());
    auto* r = frame->mutable_t_field_rig()->mutable_rotation();
    r->set_w(q.w());
    r->set_x(q.x());
    r->set_y(q.y());
    r->set_z(q.z());
  }
  return truth;
}

Target At(uint64_t track, int decision, int frame, double x, double y, double stem_length = 0.22) {
  Target t;
  t.track_id = track;
  t.decision = decision;
  t.frame_index = frame;
  t.cut_point_rig = RigPose(frame).inverse() * Eigen::Vector3d(x, y, 0.02);
  t.stem_length_m = stem_length;
  return t;
}

std::vector<Target> MakeTargets() {
  return {At(1, 3, 5, 1.0, 0, 0.204),  At(4, 1, 5, 1.2, 0.03),       At(5, 2, 5, 1.3, 0, 0.25),
          At(8, 3, 10, 1.6, 0, 0.305), At(10, 1, 5, 1.8, 0),         At(11, 1, 2, 1.9, 0, 0.20),
          At(4, 1, 8, 1.2, 0.031),     At(20, 1, 5, 5.0, 0.3),       At(21, 1, 5, 1.4, 0.03),
          At(12, 2, 20, 2.49, 0)};
}

Evaluation MakeEvaluation() {
  Evaluation e;
  e.set_first_frame(0);
  e.set_last_frame(kFrames - 1);
  e.set_duplicate_targets(1);
  e.set_unmatched_targets(2);
  const struct { uint32_t id; const char* truth; const char* decision; } crossed[] = {
      {1, "harvest", "leave"}, {2, "harvest", "none"},  {3, "harvest", "none"},   {4, "harvest", "harvest"},
      {5, "harvest", "discard"}, {6, "harvest", "none"}, {7, "harvest", "none"},  {8, "discard", "leave"},
      {9, "leave", "none"},    {10, "never", "harvest"}, {11, "harvest", "harvest"}, {12, "harvest", "discard"}};
  for (const auto& c : crossed) {
    CrossedObject* x = e.add_crossed();
    x->set_object(c.id);
    x->set_truth(c.truth);
    x->set_decision(c.decision);
  }
  const struct { uint32_t id; double length, stem; } matches[] = {
      {1, 0.203, 0.204}, {4, 0.22, 0.22}, {5, 0.22, 0.25}, {8, 0.30, 0.305}, {11, 0.22, 0.20}, {12, 0.22, 0.22}};
  for (const auto& m : matches) {
    Match* x = e.add_matches();
    x->set_object(m.id);
    x->set_length_m(m.length);
    x->set_stem_length_m(m.stem);
  }
  return e;
}

Options RegionOptions() {
  Options o;
  o.region = {-0.5, -0.4, 0.001, 1000, 800};  // x -0.5..0.5, y -0.4..0.4 m (rig)
  return o;
}

const BudgetRow& Row(const Budget& b, Cause c) { return b.rows[static_cast<int>(c)]; }

TEST(BudgetTest, EachErrorGoesToItsKnownCause) {
  Budget b;
  AddRun(MakeEvaluation(), MakeTruth(), MakeTargets(), RegionOptions(), BudgetOptions{}, &b);
  // Crossing: every object by the cause of a wrong class (ids 1, 2 near a limit), the bump by its
  // pass's median tilt (level: id 8 "other"), the edge over the whole pass (id 12 "other").
  const struct { Cause cause; int crossing, decisions, extra, lengths; } expected[] = {
      {Cause::kNotStanding, 1, 1, 0, 0}, {Cause::kBoundary, 2, 1, 0, 0}, {Cause::kNeighbour, 2, 1, 1, 0},
      {Cause::kStrongLean, 1, 1, 0, 1},  {Cause::kLean, 1, 1, 1, 0},     {Cause::kEdgeOfSight, 1, 2, 0, 0},
      {Cause::kBump, 0, 1, 0, 0},        {Cause::kOther, 4, 2, 1, 1}};
  for (const auto& x : expected) {
    SCOPED_TRACE(CauseName(x.cause));
    EXPECT_EQ(Row(b, x.cause).crossing, x.crossing);
    EXPECT_EQ(Row(b, x.cause).decisions, x.decisions);
    EXPECT_EQ(Row(b, x.cause).extra_targets, x.extra);
    EXPECT_EQ(Row(b, x.cause).lengths, x.lengths);
  }
  EXPECT_EQ(b.matches, 6);
  EXPECT_EQ(b.small_lengths, 4);
  // 15 errors; lean > 10: 2 of them, and a 30 mm length error over 6 matches: sqrt(0.03^2 / 6).
  const std::string table = BudgetTable(b, BudgetOptions{});
  EXPECT_NE(table.find("| lean > 10 deg | 2 | 13.3 % | 1 | 1 | 0 | 1 | 12.2 mm |"), std::string::npos) << table;
  EXPECT_NE(table.find("| other (map miss, association) | 4 | 26.7 % | 4 | 2 | 1 | 1 | 8.2 mm |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| **total** | 15 | 100.0 % | 12 | 10 | 3 | 2 | 14.7 mm |"), std::string::npos) << table;
  const std::string list = ErrorList(b);
  EXPECT_EQ(b.errors.size(), 15u);
  EXPECT_NE(list.find("| 0 | 12 | harvest decided discard | arm cut by the edge of sight |"), std::string::npos) << list;
  EXPECT_NE(list.find("| 0 | - | target on no object, frame 5 | other (map miss, association) |"), std::string::npos)
      << list;
  EXPECT_NE(list.find("| 0 | 5 | stem length +30.0 mm | lean > 10 deg |"), std::string::npos) << list;
}

// A 39.6 cm upright spear 23 cm off the row, every camera on the other side of it (the lab rig's
// three at 0.6 m): each arm's end, the tip's shadow, lies 0.6-1.1 m beyond the tiles (the region
// and its 0.1 m margin) in every frame, so its wrong class is the edge of sight's. A fourth camera
// across the row casts its arm back over the region: the spear's whole arm was seen.
TEST(BudgetTest, ATallSpearWhoseEveryArmEndsBeyondTheTilesIsTheEdgeOfSights) {
  sim::truth::Truth truth = MakeTruth();
  truth.clear_object();
  AddObject(&truth, 1, 2.0, 0.23, 0.396, 0, sim::truth::DISCARD);
  Evaluation e;
  e.set_first_frame(0);
  e.set_last_frame(kFrames - 1);
  CrossedObject* x = e.add_crossed();
  x->set_object(1);
  x->set_truth("discard");
  x->set_decision("harvest");
  Options o = RegionOptions();
  o.tile_margin_m = 0.1;
  o.camera_positions_rig = {{-0.39, -0.225, 0.6}, {0, -0.45, 0.6}, {0.39, -0.225, 0.6}};
  Budget b;
  AddRun(e, truth, {}, o, BudgetOptions{}, &b);
  EXPECT_EQ(Row(b, Cause::kEdgeOfSight).decisions, 1);
  o.camera_positions_rig.push_back({0, 0.45, 0.6});
  Budget across;
  AddRun(e, truth, {}, o, BudgetOptions{}, &across);
  EXPECT_EQ(Row(across, Cause::kEdgeOfSight).decisions, 0);
  EXPECT_EQ(Row(across, Cause::kOther).decisions, 1);
}

TEST(BudgetTest, BumpThresholdAboveTheTiltLeavesTheBumpUnexplained) {
  Budget b;
  BudgetOptions options;
  options.bump_tilt_deg = 1.5 * kBumpDeg;
  AddRun(MakeEvaluation(), MakeTruth(), MakeTargets(), RegionOptions(), options, &b);
  EXPECT_EQ(Row(b, Cause::kBump).decisions, 0);
  EXPECT_EQ(Row(b, Cause::kOther).decisions, 3);
}

TEST(BudgetTest, ATargetOnALyingSpearCountsThoughItDidNotCross) {
  Evaluation e = MakeEvaluation();
  e.mutable_crossed()->DeleteSubrange(9, 1);  // id 10
  Budget b;
  AddRun(e, MakeTruth(), MakeTargets(), RegionOptions(), BudgetOptions{}, &b);
  EXPECT_EQ(Row(b, Cause::kNotStanding).decisions, 1);
  EXPECT_EQ(Row(b, Cause::kNotStanding).crossing, 0);
}

TEST(BudgetTest, TargetsOfAnotherRunAreRefused) {
  std::vector<Target> targets = MakeTargets();
  targets.erase(targets.begin() + 8);  // one target on no object fewer than the evaluation counts
  Budget b;
  EXPECT_THROW(AddRun(MakeEvaluation(), MakeTruth(), targets, RegionOptions(), BudgetOptions{}, &b),
               std::invalid_argument);
  Evaluation e = MakeEvaluation();
  e.mutable_crossed(0)->set_object(99);
  EXPECT_THROW(AddRun(e, MakeTruth(), MakeTargets(), RegionOptions(), BudgetOptions{}, &b), std::invalid_argument);
}

// eval_budget as a command: its exit code and what it printed.
struct Result {
  int code = -1;
  std::string out;
};
Result RunBudget(const testing::TempDir& dir, const std::string& args) {
  const std::string log = dir.path() + "/out.txt";
  const int status = std::system((std::string(EVAL_BUDGET_BINARY) + " " + args + " > " + log + " 2>&1").c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text.str()};
}

// A run folder (evaluation.json, targets.csv) and its dataset (rig.pbtxt, frames.csv, truth.pbtxt).
std::string WriteRun(const testing::TempDir& dir, bool with_truth) {
  std::filesystem::create_directories(dir.path() + "/dataset");
  std::filesystem::create_directories(dir.path() + "/run");
  std::ifstream rig(std::string(ASPARAGUS_SOURCE_DIR) + "/deploy/config/rig.pbtxt");
  std::stringstream rig_text;
  rig_text << rig.rdbuf();
  dir.Write("dataset/rig.pbtxt", rig_text.str());
  std::string csv = "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz,delivered_mask\n";
  const sim::truth::Truth truth = MakeTruth();
  for (const auto& f : truth.frame()) {  // the truth's poses, level: the budget reads the truth's
    csv += std::to_string(f.frame_index()) + "," + std::to_string(1000000 + f.frame_index() * 18181818) + "," +
           std::to_string(f.t_field_rig().translation_m().x()) + ",0,0,1,0,0,0,7\n";
  }
  dir.Write("dataset/frames.csv", csv);
  if (with_truth) {
    std::string text;
    google::protobuf::TextFormat::PrintToString(truth, &text);
    dir.Write("dataset/truth.pbtxt", text);
  }
  Evaluation e = MakeEvaluation();
  e.set_dataset(dir.path() + "/dataset");
  WriteTargets(dir.path() + "/run/targets.csv", MakeTargets());
  return dir.Write("run/evaluation.json", ToJson(e));
}

TEST(EvalBudgetCommandTest, PrintsTheTableOfARun) {
  testing::TempDir dir;
  const Result r = RunBudget(dir, WriteRun(dir, true));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("| rig bump | 1 | 6.7 % | 0 | 1 | 0 | 0 | 0.0 mm |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| **total** | 15 |"), std::string::npos) << r.out;
}

TEST(EvalBudgetCommandTest, BadInputIsNamedWithExitCode2) {
  testing::TempDir dir;
  const std::string json = WriteRun(dir, false);
  Result r = RunBudget(dir, json);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(dir.path() + "/dataset/truth.pbtxt"), std::string::npos) << r.out;

  r = RunBudget(dir, dir.path() + "/nowhere/evaluation.json");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(dir.path() + "/nowhere/evaluation.json: cannot be read"), std::string::npos) << r.out;

  const std::string bad = dir.Write("run/evaluation.json", "{\"targets\": ");
  r = RunBudget(dir, bad);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(bad + ": not an evaluation"), std::string::npos) << r.out;

  Evaluation e = MakeEvaluation();
  e.set_dataset(dir.path() + "/nowhere");
  const std::string lost = dir.Write("run/evaluation.json", ToJson(e));
  r = RunBudget(dir, lost);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(lost + ": its dataset " + dir.path() + "/nowhere cannot be read"), std::string::npos) << r.out;

  r = RunBudget(dir, "--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("usage: eval_budget"), std::string::npos) << r.out;
}

TEST(EvalBudgetCommandTest, MissingTargetsAreNamed) {
  testing::TempDir dir;
  const std::string json = WriteRun(dir, true);
  std::filesystem::remove(dir.path() + "/run/targets.csv");
  const Result r = RunBudget(dir, json);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(dir.path() + "/run/targets.csv: cannot be read"), std::string::npos) << r.out;
}

}  // namespace
// A lockstep run that stopped before its last instant is refused by eval_table, naming the count
// (a run cut after 166 of 367 instants was pooled as a whole bed before).
TEST(EvaluationTest, ALockstepRunCutShortIsIncomplete) {
  Evaluation e;
  e.set_pacing("lockstep");
  e.set_triggers(367);
  e.set_instants(367);
  EXPECT_EQ(Incomplete(e), "");
  e.set_instants(166);
  EXPECT_EQ(Incomplete(e), "a lockstep run cut short: 166 of 367 instants reached the tracker");
  e.set_pacing("realtime");  // a realtime run drops instants under load: its figures say so themselves
  EXPECT_EQ(Incomplete(e), "");
}

// eval_table names such a run for what it is (not a rejected configuration), exit code 2; a
// complete run is pooled.
TEST(EvalTableCommandTest, ARunCutShortIsNamedIncomplete) {
  testing::TempDir dir;
  Evaluation e;
  e.set_pacing("lockstep");
  e.set_triggers(367);
  e.set_instants(166);
  const std::string cut = dir.Write("cut.json", ToJson(e));
  e.set_instants(367);
  const std::string whole = dir.Write("whole.json", ToJson(e));
  auto run = [&](const std::string& args) {
    const std::string log = dir.path() + "/out.txt";
    const int status = std::system((std::string(EVAL_TABLE_BINARY) + " " + args + " > " + log + " 2>&1").c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, text.str());
  };
  const auto [code, out] = run("--row lab " + whole + " " + cut);
  EXPECT_EQ(code, 2) << out;
  EXPECT_EQ(out, "eval_table: " + cut +
                     ": incomplete run, not pooled: a lockstep run cut short: 166 of 367 instants reached the tracker\n");
  const auto [whole_code, whole_out] = run("--row lab " + whole);
  EXPECT_EQ(whole_code, 0) << whole_out;
  EXPECT_NE(whole_out.find("| lab |"), std::string::npos) << whole_out;
}

}  // namespace asparagus::eval
