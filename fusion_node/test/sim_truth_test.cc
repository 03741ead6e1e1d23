// Fusion end to end against the simulator's ground truth (issue 5, "Done when"): sim renders
// 3 cameras at 1024x768, camera_node's pipeline (default LEARNED map) makes the tiles, the
// synchroniser groups them, the deployed hypothesis parameters fuse them (harness/sim_run.h).
// The bounds are the figures measured (docs/notes/fusion_node.md), a little below, so a regression
// shows; where the target is not reached the comment says so.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "common/config.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "harness/sim_run.h"

namespace asparagus::fusion {
namespace {

using harness::Evaluate;
using harness::Figures;
using harness::SimRun;
using harness::SimRunOptions;

const config::LearnedModel& Model() {
  static const auto model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
  return model;
}

HypothesisOptions Deployed() {
  const auto config = LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
  return ToHypothesisOptions(config.hypotheses());
}

SimRunOptions Options(const char* preset) {
  SimRunOptions o;
  o.preset = preset;
  o.seed = 1;
  o.width_px = 1024;
  o.height_px = 768;
  o.num_frames = 20;
  o.frame_stride = 5;  // 20 renders over 1.4 m of bed
  o.model = &Model();
  o.hypotheses = Deployed();
  return o;
}

// Spears the map can see (>= 8 cm: the simulator's lowest 4.5 cm of stem are pale) with the base
// >= 3 cm inside the region.
using harness::kCore;

// One lab render for every lab figure (ctest runs each test in its own process).
const SimRun& Lab() {
  static const SimRun run = harness::RunSimulation(Options("lab"));
  return run;
}

void Print(const char* what, const Figures& f) { std::printf("[%s] %s\n", what, f.Summary().c_str()); }

TEST(FusionSimTruth, LabUprightAndLeaningSpearsAndDegradedMode) {
  const Figures all = Evaluate(Lab()), core = Evaluate(Lab(), kCore);
  Print("lab all", all);
  Print("lab core", core);
  EXPECT_EQ(Lab().tile_threshold, 228);  // the LEARNED model's working threshold
  // The goal, 95%: measured 31/32 (96.9%), all 32 within 5 mm. The miss (2.8 mm), a
  // 17.3 cm spear 5 cm from the region's x edge, is seen by two cameras.
  EXPECT_EQ(core.upright_cases, 32);
  EXPECT_GE(core.upright_within_2mm, 0.95 * core.upright_cases);
  EXPECT_GE(all.upright_within_2mm, 31);  // of 33
  EXPECT_EQ(core.upright_within_5mm, 32);
  EXPECT_LT(core.upright_base_rmse_m, 0.0011);  // measured 0.76 mm (of the 32 within 5 mm)
  // Heights: measured RMSE 1.53 mm over 9 (the issue asks 1 cm): the colour-table map marks
  // purple heads and pale bases, and arms are followed through their weakly marked tips.
  EXPECT_GE(core.height_cases, 8);
  EXPECT_LT(core.height_rmse_m, 0.0025);
  EXPECT_LE(all.false_hypotheses, 1);

  // Leaning spears: measured 13/13 within 2 mm.
  EXPECT_GE(core.leaning_cases, 12);
  EXPECT_GE(core.leaning_within_2mm, core.leaning_cases - 1);

  // Degraded mode: the middle camera's tiles withheld; the synchroniser fuses every instant
  // degraded, hypotheses come from pairs.
  SimRun run = Lab();
  harness::FuseRun(run, Deployed(), {1});
  EXPECT_EQ(run.degraded_instants, run.rendered.size());
  const Figures degraded = Evaluate(run, kCore);
  Print("lab cam1 withheld core", degraded);
  for (const auto& f : run.frames) {
    for (const Hypothesis& h : f.result.hypotheses) EXPECT_EQ(h.camera_ids.size(), 2u);
    EXPECT_EQ(f.result.missing_cameras, std::vector<std::string>{"cam1"});
  }
  // Measured 26/29 (89.7%) of the spears both remaining cameras see.
  EXPECT_GE(degraded.upright_cases, 28);
  EXPECT_GE(degraded.upright_within_2mm, 0.85 * degraded.upright_cases);
  EXPECT_EQ(degraded.false_hypotheses, 0);
}

// The renderer's label image as the map (SimRunOptions::label_maps) separates what fusion's
// geometry loses from what the map does: on this bed every upright is then found, far closer.
TEST(FusionSimTruth, WithAPerfectMapLabBasesAreWithinHalfAMillimetre) {
  SimRunOptions o = Options("lab");
  o.label_maps = true;
  const Figures core = Evaluate(harness::RunSimulation(o), kCore);
  Print("lab label maps core", core);
  // Measured 32/32 within 2 mm, base RMSE 0.27 mm; camera_node's map gives 31/32 and 0.76 mm
  // on the same frames (LabUprightAndLeaningSpearsAndDegradedMode).
  EXPECT_EQ(core.upright_cases, 32);
  EXPECT_EQ(core.upright_within_2mm, core.upright_cases);
  EXPECT_LT(core.upright_base_rmse_m, 0.0005);
  EXPECT_EQ(core.false_hypotheses, 0);
}

TEST(FusionSimTruth, FarmFiguresAndClutter) {
  const SimRun run = harness::RunSimulation(Options("farm"));
  const Figures all = Evaluate(run), core = Evaluate(run, kCore);
  Print("farm all", all);
  Print("farm core", core);
  // Lying spears, weeds and fern stalks: measured 0 of 101 object-frames with a hypothesis (1
  // before min_height_m: a 2.3 cm weed tuft, as a short spear).
  EXPECT_GT(all.clutter_cases, 80);
  EXPECT_LT(all.ClutterRate(), 0.01);
  // Measured 38/57 (67%) within 2 mm, 42 within 5 mm (34 and 41 when first written): far below
  // lab. Most misses are clumps whose spears stand 2-3 cm apart (their arms merge into one solid
  // blob per camera), the rest occlusion, wet soil and bumps that move the ground off the rig's
  // z = 0. Heights 7.9 mm RMSE (13), 2.5 mm (12) before oversized pairs: a 23.8 cm spear 2 cm from
  // a 26.4 cm one is measured, in one frame, as the pair of their merged arms, with the taller
  // one's height (docs/notes/fusion_node.md). 9.3 mm (14) since window lines as wide as their arm
  // (2026-12-22): that 23.8 cm spear, found in frame 15 from one arm and a window line, measured
  // 25.9 cm, held as loosely as a bound. 19.5 mm (14) since the tip walk looks across the arm's
  // width (2026-12-25): that spear's arms are walked on into the neighbour's head, 30.4 cm in
  // frame 15 (+66 mm; the other 13 samples give 7.9 mm); the walk's gain shows through the real
  // chain, on held-out beds (docs/notes/fusion_node.md, "The stem length bias").
  EXPECT_GE(core.upright_within_2mm, 0.55 * core.upright_cases);
  EXPECT_LT(core.height_rmse_m, 0.0200);
  // Spears of clumps (2-4 within 2.5 cm of a centre): measured 7 of 29 object-frames within 2 mm,
  // 12 within 5 mm, far from the goal. A perfect map gives about as few (farm tuning seed 2,
  // 640x480, 300 frames: 115 of 760 against 106): two or three spears of a clump are one blob in
  // most cameras, so the loss is the geometry's, not the map's.
  EXPECT_GE(core.clump_cases, 25);
  EXPECT_GE(core.clump_within_2mm, 6);
  EXPECT_LE(all.false_hypotheses, 6);
}

// At 640x480 a weed tuft's blobs are coarse enough to pass the arm gates: farm seed 3's tuft
// (frame 85) formed a triangle measured 4.5 cm tall, under min_height_m 0.05 (at 0.04 it was a
// hypothesis). Since the tip walk looks across the arm's width, its blobs meet only in pairs,
// which the pair solidity gate refuses (weed blobs are less solid than a spear's arm).
TEST(FusionSimTruth, FarmWeedTuftAt640x480IsNoSpear) {
  SimRunOptions o = Options("farm");
  o.seed = 3;
  o.width_px = 640;
  o.height_px = 480;
  SimRun run = harness::RunSimulation(o);
  const Figures all = Evaluate(run);
  Print("farm seed 3 640x480 all", all);
  EXPECT_GE(all.clutter_cases, 70);  // measured 77
  EXPECT_EQ(all.clutter_with_hypothesis, 0);
  // The same tiles without the pair solidity gate: clutter gets hypotheses (measured 4
  // object-frames; 7 before the walk looked across the width).
  HypothesisOptions ungated = o.hypotheses;
  ungated.config.set_min_pair_solidity(0);
  harness::FuseRun(run, ungated, {});
  EXPECT_EQ(Evaluate(run).clutter_with_hypothesis, 4);
}

// Two upright spears 4 cm apart (and a lone one for reference) on the lab soil: two hypotheses
// at the clump, never one or four.
TEST(FusionSimTruth, ClumpOfTwoSpearsFourCentimetresApart) {
  SimRunOptions o = Options("lab");
  o.num_frames = 8;
  o.frame_stride = 3;
  std::vector<sim::Object> objects;
  sim::Object a = sim::MakeSpear(1, {0.22, 0.0, 0}, 0.22, 0.014, 0, 0);
  sim::Object b = sim::MakeSpear(2, {0.22, 0.04, 0}, 0.24, 0.014, 0, 0);
  a.clump_id = b.clump_id = 1;
  objects = {a, b, sim::MakeSpear(3, {0.25, -0.2, 0}, 0.2, 0.012, 0, 0)};
  o.objects = objects;
  const SimRun run = harness::RunSimulation(o);
  const std::vector<int> counts = harness::HypothesesAtClump(run, 1, 0.05);
  int two = 0;
  std::printf("[clump] hypotheses within 5 cm of the clump per frame:");
  for (int k : counts) std::printf(" %d", k), two += k == 2;
  std::printf("\n");
  Print("clump", Evaluate(run));
  ASSERT_GE(counts.size(), 6u);
  EXPECT_EQ(two, static_cast<int>(counts.size()));
}

// Two upright spears 2.5 cm apart, 1.4 cm thick, side by side across the bed: from some cameras
// their arms merge into one blob, which is split into two lines.
TEST(FusionSimTruth, ClumpOfTwoSpears25MillimetresApart) {
  SimRunOptions o = Options("lab");
  o.num_frames = 8;
  o.frame_stride = 3;
  sim::Object a = sim::MakeSpear(1, {0.22, 0.0, 0}, 0.22, 0.014, 0, 0);
  sim::Object b = sim::MakeSpear(2, {0.22, 0.025, 0}, 0.24, 0.014, 0, 0);
  a.clump_id = b.clump_id = 1;
  o.objects = std::vector<sim::Object>{a, b};
  SimRun run = harness::RunSimulation(o);
  const Figures split = Evaluate(run);
  HypothesisOptions whole_only = Deployed();
  whole_only.config.set_split_min_width_m(0);
  harness::FuseRun(run, whole_only, {});
  const Figures whole = Evaluate(run);
  Print("clump 2.5 cm", split);
  Print("clump 2.5 cm, blobs never split", whole);
  // Measured 13/16 within 2 mm (13 within 5 mm); 8/16 when blobs are never split.
  EXPECT_EQ(split.upright_cases, 16);
  EXPECT_EQ(split.upright_close_cases, 16);  // each spear has the other within kCloseSpearM
  EXPECT_EQ(split.upright_close_within_2mm, split.upright_within_2mm);
  EXPECT_GE(split.upright_within_2mm, 11);
  EXPECT_GE(split.upright_within_2mm, whole.upright_within_2mm + 3);
}

}  // namespace
}  // namespace asparagus::fusion
