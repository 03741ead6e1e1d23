// Estimates the paper's empirical constants mu_A (typical arm area), mu_l and sigma_l (mean and
// standard deviation of arm length) from scenes with known truth, and prints them as the
// `hypotheses` lines of a fusion_node config. Options and scenes: kUsage. An arm counts for a
// spear when the spear's true base lies at its near end (the hypothesis gates of the default
// options); its length is from the base to its far end, as the acceptance test measures it.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

#include <algorithm>
#include <vector>

#include "common/command_line.h"
#include "common/config.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/hypotheses.h"
#include "fusion_node/test/ray_scene.h"
#include "harness/sim_run.h"

using namespace asparagus;
using namespace asparagus::fusion;

namespace {

// --help prints it; a bad option exits 2 naming it.
constexpr char kUsage[] =
    "usage: fusion_calibrate [--scenes N] [--seed S] [--min_height_m H] [--max_height_m H]\n"
    "       fusion_calibrate --preset lab|farm [--seed S] [--frames N] [--stride K] [--resolution WxH]\n"
    "                        [--min_height_m H] [--max_height_m H]\n"
    "Prints typical_arm_area_m2, arm_length_mean_m and arm_length_sigma_m measured on upright\n"
    "spears --min_height_m..--max_height_m tall (default 0.08..0.30):\n"
    "  without --preset: --scenes (10) scenes of 12 spears rendered from exact ray geometry on the\n"
    "    default rig (fusion_node/test/ray_scene.h), fused with the library's default options;\n"
    "  --preset: a simulated sequence (--frames 30, --stride 5) rendered by sim/ and mapped by\n"
    "    camera_node's pipeline with the LEARNED model (harness/sim_run.h), fused with the\n"
    "    deployed options; also prints the heights' median shortfall 1 - h / h_true over hypotheses\n"
    "    within 2 mm of a base whose arms lie inside the region (what the map leaves unmarked at the\n"
    "    top of a stem).\n";

// The sim mode: arms of upright spears whose true base lies on the arm's line at its near end
// (within the hidden stem foot allowance of the deployed config).
int CalibrateOnSimulation(harness::SimRunOptions o, double min_h, double max_h) {
  const auto config = LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
  const auto model = LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
  o.model = &model;
  o.hypotheses = ToHypothesisOptions(config.hypotheses());
  const harness::SimRun run = harness::RunSimulation(o);
  double n = 0, sum_a = 0, sum_l = 0, sum_ll = 0;
  std::vector<double> unmarked;
  for (const auto& frame : run.frames) {
    for (const auto& v : frame.objects) {
      if (v.object->kind != sim::ObjectKind::kUprightSpear || v.object->height_m < min_h ||
          v.object->height_m > max_h)
        continue;
      const Eigen::Vector2d base = v.base_rig.head<2>();
      for (const Arm& a : frame.result.arms) {
        if (!a.usable || a.split_from >= 0) continue;  // a clump's lines are not single arms
        const Eigen::Vector2d d = base - a.centroid_m;
        const double along = d.dot(a.axis);
        const double across = std::abs(a.axis.x() * d.y() - a.axis.y() * d.x());
        const double z = a.camera_rig.z(), hh = o.hypotheses.config.hidden_base_height_m();
        const double hidden = hh * (base - a.camera_rig.head<2>()).norm() / (z - hh);
        if (across > 0.003 || along < a.near_m - o.hypotheses.config.base_before_near_m() - hidden ||
            along > a.near_m + 0.02)
          continue;
        const double l = a.far_m - along;
        n += 1;
        sum_a += a.area_m2;
        sum_l += l;
        sum_ll += l * l;
      }
      if (!v.arms_inside_region || v.cameras_seeing < 2) continue;
      for (const fusion::Hypothesis& h : frame.result.hypotheses) {
        if ((h.base_rig - base).norm() <= 0.002) unmarked.push_back(1.0 - h.height_m / v.object->height_m);
      }
    }
  }
  if (n < 2 || unmarked.empty()) {
    std::fprintf(stderr, "fusion_calibrate: too few arms (%g) or heights (%zu) matched\n", n, unmarked.size());
    return 1;
  }
  std::sort(unmarked.begin(), unmarked.end());
  const double mu_l = sum_l / n;
  std::printf("# fusion_calibrate: %s seed %llu, %d frames (stride %d) %dx%d, LEARNED map; %g arms of upright "
              "spears %.2f..%.2f m tall\n",
              o.preset.c_str(), static_cast<unsigned long long>(o.seed), o.num_frames, o.frame_stride, o.width_px,
              o.height_px, n, min_h, max_h);
  std::printf("# heights' median shortfall 1 - h / h_true: %.3g (%zu heights, %.3f..%.3f)\n",
              unmarked[unmarked.size() / 2], unmarked.size(), unmarked.front(), unmarked.back());
  std::printf("typical_arm_area_m2: %.6g\narm_length_mean_m: %.4g\narm_length_sigma_m: %.4g\n", sum_a / n, mu_l,
              std::sqrt(std::max(0.0, sum_ll / n - mu_l * mu_l)));
  return 0;
}

// The command line; UsageError naming a bad option.
struct CalibrateArgs {
  int scenes = 10;
  uint64_t seed = 1;
  double min_h = 0.08, max_h = 0.30;
  bool sim_mode = false;
  harness::SimRunOptions sim;
};

const CommandSpec kSpec{{"--preset", "--frames", "--stride", "--resolution", "--scenes", "--seed", "--min_height_m",
                         "--max_height_m"}};

CalibrateArgs ParseArgs(const CommandLine& c) {
  CalibrateArgs a;
  a.sim_mode = c.Has("--preset");
  a.sim.preset = c.Text("--preset", a.sim.preset);
  a.sim.num_frames = static_cast<int>(c.Integer("--frames", 30));
  a.sim.frame_stride = static_cast<int>(c.Integer("--stride", 5));
  const std::string resolution = c.Text("--resolution");
  if (!resolution.empty() && std::sscanf(resolution.c_str(), "%dx%d", &a.sim.width_px, &a.sim.height_px) != 2)
    throw UsageError("--resolution needs WxH, got '" + resolution + "'");
  a.scenes = static_cast<int>(c.Integer("--scenes", a.scenes));
  a.seed = static_cast<uint64_t>(c.Integer("--seed", static_cast<long>(a.seed)));
  a.min_h = c.Number("--min_height_m", a.min_h);
  a.max_h = c.Number("--max_height_m", a.max_h);
  return a;
}

// The ray-scene mode: arms of upright spears whose true base lies on the arm's line at its near end.
int CalibrateOnRayScenes(int scenes, uint64_t seed, double min_h, double max_h) {
  const GroundGrid region = testing::DefaultRegion();
  const auto cameras = testing::ArcCameras();
  HypothesisOptions options;
  HypothesisFinder finder(options, region);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(-0.35, 0.35), y(-0.2, 0.25), h(min_h, max_h), r(0.004, 0.009);
  double n = 0, sum_a = 0, sum_l = 0, sum_ll = 0;
  for (int s = 0; s < scenes; ++s) {
    std::vector<testing::Stem> stems;
    while (stems.size() < 12) {
      const Eigen::Vector2d b(x(rng), y(rng));
      bool far = true;
      for (const auto& st : stems) far = far && (st.base.head<2>() - b).norm() >= 0.1;
      if (far) stems.push_back(testing::UprightSpear(b, h(rng), r(rng)));
    }
    const FusionResult result = finder.Find(testing::RenderInstant(cameras, stems, region, s));
    for (const Arm& a : result.arms) {
      if (!a.usable || a.split_from >= 0) continue;  // a clump's lines are not single arms
      for (const auto& st : stems) {
        const Eigen::Vector2d d = st.base.head<2>() - a.centroid_m;
        const double along = d.dot(a.axis);
        const double across = std::abs(a.axis.x() * d.y() - a.axis.y() * d.x());
        if (across > 0.003 || along < a.near_m - 0.002 || along > a.near_m + 0.02) continue;
        const double l = a.far_m - along;
        n += 1;
        sum_a += a.area_m2;
        sum_l += l;
        sum_ll += l * l;
      }
    }
  }
  if (n < 2) {
    std::fprintf(stderr, "fusion_calibrate: too few arms matched (%g)\n", n);
    return 1;
  }
  const double mu_l = sum_l / n;
  std::printf("# fusion_calibrate: %g arms of upright spears %.2f..%.2f m tall, %d scenes, seed %llu\n",
              n, min_h, max_h, scenes, static_cast<unsigned long long>(seed));
  std::printf("typical_arm_area_m2: %.6g\narm_length_mean_m: %.4g\narm_length_sigma_m: %.4g\n",
              sum_a / n, mu_l, std::sqrt(std::max(0.0, sum_ll / n - mu_l * mu_l)));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return RunCommand("fusion_calibrate", argc, argv, kSpec, kUsage, ParseArgs, [](CalibrateArgs a) {
    if (!a.sim_mode) return CalibrateOnRayScenes(a.scenes, a.seed, a.min_h, a.max_h);
    a.sim.seed = a.seed;
    return CalibrateOnSimulation(a.sim, a.min_h, a.max_h);
  });
}
