// The tracker on the simulator's ground truth (sim/): its scenes ("lab", "farm": clumps of 2-4
// spears within 5 cm, leaning spears, bumps) and rig motion, with each standing spear turned into
// the hypothesis fusion would give (seeded noise of fusion's size: 1.5 mm base, 4 mm height).
// Lying spears, weeds and fern stalks give no hypothesis here: whether fusion rejects them is
// fusion's test, so "no target for them" is only checked as "no target off a standing spear".
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "common/config.h"
#include "common/rig.h"
#include "sim/sequence.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {
namespace {

struct SimCase {
  const char* preset;
  double speed_mps;
};

class SimTruthTest : public ::testing::TestWithParam<SimCase> {};

TEST_P(SimTruthTest, DecisionsMatchTheHarvestClasses) {
  const SimCase c = GetParam();
  sim::SimOptions so = sim::PresetOptions(c.preset);
  so.seed = 17;
  so.motion.speed_mps = c.speed_mps;
  so.num_frames = static_cast<int64_t>(8.0 / c.speed_mps * 55);  // 8 m of bed
  const sim::Simulation simulation = sim::MakeSimulation(so);
  const auto config = LoadConfig<config::TrackerNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/tracker_node.pbtxt");
  const TrackerOptions o = ToTrackerOptions(config, simulation.rig);
  Tracker tracker(o);
  const config::GroundRegion& region = simulation.rig.ground_region();

  std::mt19937_64 rng(so.seed);
  std::normal_distribution<double> n01(0, 1);
  const double base_sigma = 0.0015, height_sigma = 0.004;
  std::map<int, int> first_seen;
  std::vector<CameraModel> cameras;
  for (const auto& cam : simulation.rig.camera()) cameras.push_back(ToCameraModel(cam));
  struct Decided {
    int frame;
    HarvestTarget target;
    int object;
    double error_m;
  };
  std::vector<Decided> decided;
  const Pose3 T0 = simulation.frames.front().T_field_rig;
  Pose3 previous = T0;
  const double dt = 1.0 / simulation.rig.trigger_rate_hz();
  for (const sim::FrameState& f : simulation.frames) {
    bool any = false;
    for (bool d : f.delivered) any = any || d;
    const Pose3 T_rig_field = f.T_field_rig.inverse();
    StepInput in;
    in.stamp = f.stamp_ns;
    for (const sim::Object& obj : simulation.scene.objects) {
      if (obj.kind != sim::ObjectKind::kUprightSpear && obj.kind != sim::ObjectKind::kLeaningSpear) continue;
      // The base where the stem meets the ground, seen along the rig's z (bumps tilt the rig).
      const Eigen::Vector3d p = T_rig_field * obj.base_field;
      if (p.x() < region.x_min_m() || p.x() > region.x_max_m() || p.y() < region.y_min_m() || p.y() > region.y_max_m()) {
        continue;
      }
      // Fusion needs the base in two cameras' images (two arms cross there); the decision delay
      // counts from the first such frame.
      int seeing = 0;
      for (size_t cam = 0; cam < cameras.size(); ++cam) {
        if (!f.delivered[cam]) continue;
        const auto px = cameras[cam].Project(f.T_rig_cam[cam].inverse() * p);
        seeing += px && cameras[cam].InImage(*px);
      }
      if (seeing < 2) continue;
      Hypothesis h;
      h.base_rig = p.head<2>() + base_sigma * Eigen::Vector2d(n01(rng), n01(rng));
      h.base_covariance_m2 = Eigen::Matrix2d::Identity() * base_sigma * base_sigma;
      h.stem_length_m = obj.length_m + height_sigma * n01(rng);
      h.stem_length_variance_m2 = height_sigma * height_sigma;
      h.score = 0.3;
      if (any) {
        in.hypotheses.push_back(h);
        first_seen.emplace(obj.id, static_cast<int>(f.index));
      }
    }
    // Wheel odometry: distance over the last interval, rig frame, 1 cm/s noise.
    Odometry odo;
    odo.velocity_rig_m_s = (previous.inverse() * f.T_field_rig).translation().head<2>() / dt +
                       0.01 * Eigen::Vector2d(n01(rng), n01(rng));
    odo.velocity_covariance_m2_s2 = Eigen::Matrix2d::Identity() * 1e-4;
    previous = f.T_field_rig;
    if (f.index == 0) odo.velocity_rig_m_s = Eigen::Vector2d(c.speed_mps, 0);
    in.odometry = odo;
    if (!any) continue;  // every camera dropped it: nothing reaches the tracker
    const StepResult r = tracker.Step(in);
    for (const HarvestTarget& t : r.targets) {
      Decided d{static_cast<int>(f.index), t, -1, 0.01};
      for (const sim::Object& obj : simulation.scene.objects) {
        if (obj.kind != sim::ObjectKind::kUprightSpear && obj.kind != sim::ObjectKind::kLeaningSpear) continue;
        const double e = ((T_rig_field * obj.base_field).head<2>() - t.cut_point_rig.head<2>()).norm();
        if (e < d.error_m) {
          d.error_m = e;
          d.object = obj.id;
        }
      }
      decided.push_back(d);
    }
  }

  std::map<int, std::vector<const Decided*>> per_object;
  int false_targets = 0;
  double sum2 = 0;
  int n = 0;
  for (const Decided& d : decided) {
    if (d.object < 0) {
      ++false_targets;
      continue;
    }
    per_object[d.object].push_back(&d);
    sum2 += d.error_m * d.error_m;
    ++n;
  }
  int confusion[3][3] = {};
  int clear = 0, right = 0, missing = 0, several = 0, harvest_not_once = 0, max_latency = 0;
  std::map<int, int> latency;
  for (const sim::Object& obj : simulation.scene.objects) {
    if (!first_seen.count(obj.id)) continue;
    auto it = per_object.find(obj.id);
    // A spear first seen in the last frames may not be decided yet when the run ends.
    if (it == per_object.end()) {
      if (first_seen.at(obj.id) < so.num_frames - 15) ++missing;
      continue;
    }
    if (it->second.size() > 1) ++several;
    const Decided& d = *it->second.front();
    const int frames = d.frame - first_seen.at(obj.id);
    ++latency[frames];
    max_latency = std::max(max_latency, frames);
    int harvest = 0;
    for (const Decided* x : it->second) harvest += x->target.decision == Decision::kHarvest;
    if (obj.harvest == sim::HarvestClass::kHarvest && obj.kind == sim::ObjectKind::kUprightSpear &&
        std::min(obj.length_m - o.rig.harvest_min_m, o.rig.harvest_max_m - obj.length_m) > 0.005 && harvest != 1) {
      ++harvest_not_once;
    }
    if (obj.kind != sim::ObjectKind::kUprightSpear) continue;
    if (std::min(std::abs(obj.length_m - o.rig.harvest_min_m), std::abs(obj.length_m - o.rig.harvest_max_m)) <= 0.005) continue;
    const int truth = static_cast<int>(obj.harvest) - 1;  // kHarvest, kDiscard, kLeave = 1, 2, 3
    const int got = static_cast<int>(d.target.decision) - 1;
    ++confusion[truth][got];
    ++clear;
    right += truth == got;
  }
  const double rmse = n ? std::sqrt(sum2 / n) : 0;
  std::printf("[sim %s %.1f m/s] %zu targets; upright spears > 5 mm from a boundary right %d/%d (%.1f%%); cut point "
              "RMSE %.2f mm; missing %d, several %d, false %d\n",
              c.preset, c.speed_mps, decided.size(), right, clear, clear ? 100.0 * right / clear : 0, rmse * 1e3, missing,
              several, false_targets);
  const char* names[3] = {"harvest", "discard", "leave  "};
  for (int i = 0; i < 3; ++i) std::printf("    %s %4d %4d %4d\n", names[i], confusion[i][0], confusion[i][1], confusion[i][2]);
  std::printf("    frames from the first frame seen by two cameras to the decision:");
  for (const auto& [frames, count] : latency) std::printf(" %d:%d", frames, count);
  std::printf("\n");
  EXPECT_GT(clear, 20);
  EXPECT_GE(right, 0.98 * clear);
  EXPECT_EQ(missing, 0);
  EXPECT_EQ(several, 0);
  EXPECT_EQ(false_targets, 0);
  EXPECT_EQ(harvest_not_once, 0);
  EXPECT_LT(rmse, 0.002);
  EXPECT_LE(max_latency, 10);
}

INSTANTIATE_TEST_SUITE_P(Presets, SimTruthTest,
                         ::testing::Values(SimCase{"lab", 1.5}, SimCase{"lab", 2.0}, SimCase{"farm", 1.5},
                                           SimCase{"farm", 2.0}),
                         [](const auto& info) {
                           return std::string(info.param.preset) + (info.param.speed_mps == 1.5 ? "1_5" : "2_0");
                         });

}  // namespace
}  // namespace asparagus::tracker
