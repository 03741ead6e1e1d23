// Ego-motion from successive fused ground images against the simulator's truth (issue 6):
// renders a preset at a speed and camera size (harness/sim_run.h: sim -> camera
// pipeline -> fusion), runs FlowEgoMotion over the fused images and prints the per-frame error
// of the rig's translation (median, p95, max), the stated sigma against the error, and failures.
// Usage: tracker_ego_motion_eval [--preset lab|farm] [--speed M_PER_S] [--size WxH] [--frames N]
//        [--seed S] [--dump DIR] [--verbose] [--window PX] [--spacing PX] [--patches N] [--levels N]
//        [--inlier PX] [--scale N] [--outlier SIGMAS] [--inflation F]
// --dump writes the fused images (%06d.png) and truth.csv (frame, rig pose in the field frame
// x y z qw qx qy qz, each camera's position in the rig frame) to an existing folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "common/command_line.h"
#include "common/config.h"
#include "common/rig.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "harness/sim_run.h"
#include "tracker_node/ego_motion.h"

namespace {

using namespace asparagus;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

constexpr const char* kUsage =
    "usage: tracker_ego_motion_eval [--preset lab|farm] [--speed M_PER_S] [--size WxH] [--frames N] [--seed S]\n"
    "  [--dump DIR] [--verbose] [--window PX] [--spacing PX] [--patches N] [--levels N] [--inlier PX]\n"
    "  [--scale N] [--outlier SIGMAS] [--inflation F]   (EgoMotionConfig, its defaults otherwise)\n";

struct Args {
  harness::SimRunOptions sim;
  std::string dump;
  config::EgoMotionConfig flow;
  bool verbose = false;
};

const CommandSpec kSpec{{"--preset", "--speed", "--size", "--frames", "--seed", "--dump", "--window", "--spacing",
                         "--patches", "--levels", "--inlier", "--scale", "--outlier", "--inflation"},
                        {"--verbose"}};

Args ParseArgs(const CommandLine& c) {
  Args a;
  harness::SimRunOptions& o = a.sim;
  o.preset = c.Text("--preset", "lab");
  o.speed_mps = c.Number("--speed", o.speed_mps, 0);
  o.num_frames = static_cast<int>(c.Integer("--frames", 30, 2));
  o.seed = static_cast<uint64_t>(c.Integer("--seed", static_cast<long>(o.seed), 0));
  o.width_px = 640;
  o.height_px = 480;
  if (c.Has("--size") && std::sscanf(c.Text("--size").c_str(), "%dx%d", &o.width_px, &o.height_px) != 2) {
    throw UsageError("--size must be WxH, got '" + c.Text("--size") + "'");
  }
  a.dump = c.Text("--dump");
  config::EgoMotionConfig& f = a.flow;
  auto count = [&](const char* name, uint32_t fallback) { return static_cast<uint32_t>(c.Integer(name, fallback, 0)); };
  f.set_window_px(count("--window", f.window_px()));
  f.set_min_corner_distance_px(c.Number("--spacing", f.min_corner_distance_px()));
  f.set_max_corners(count("--patches", f.max_corners()));
  f.set_pyramid_levels(count("--levels", f.pyramid_levels()));
  f.set_inlier_threshold_px(c.Number("--inlier", f.inlier_threshold_px()));
  f.set_working_scale(count("--scale", f.working_scale()));
  f.set_outlier_sigmas(c.Number("--outlier", f.outlier_sigmas()));
  f.set_sigma_inflation(c.Number("--inflation", f.sigma_inflation()));
  a.verbose = c.Has("--verbose");
  return a;
}

}  // namespace

int Run(const Args& args) {
  harness::SimRunOptions o = args.sim;
  const std::string& dump = args.dump;
  const bool verbose = args.verbose;
  const config::EgoMotionConfig& flow_options = args.flow;
  static const auto model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
  o.model = &model;
  const auto fusion_config =
      LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
  o.hypotheses = fusion::ToHypothesisOptions(fusion_config.hypotheses());
  o.hypotheses.fused_image = true;
  tracker::FlowEgoMotion flow{flow_options};  // checks the options before the render
  const harness::SimRun run = harness::RunSimulation(o);
  const GroundGrid grid = ToGroundGrid(run.simulation.rig.ground_region());

  std::vector<double> errors, normalised;
  int failures = 0, used = 0;
  const sim::FrameState* previous = nullptr;
  FILE* truth_csv = dump.empty() ? nullptr : std::fopen((dump + "/truth.csv").c_str(), "w");
  if (!dump.empty() && !truth_csv) throw std::runtime_error("cannot write " + dump + "/truth.csv (the folder must exist)");
  for (const auto& frame : run.frames) {
    const sim::FrameState& state = run.simulation.frames[static_cast<size_t>(frame.index)];
    if (!dump.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "/%06lld.png", static_cast<long long>(frame.index));
      cv::imwrite(dump + name, frame.result.fused_image);
      const Pose3& T = state.T_field_rig;
      const Eigen::Quaterniond q(T.linear());
      std::fprintf(truth_csv, "%lld,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f", static_cast<long long>(frame.index),
                   T.translation().x(), T.translation().y(), T.translation().z(), q.w(), q.x(), q.y(), q.z());
      for (const Pose3& c : state.T_rig_cam)
        std::fprintf(truth_csv, ",%.6f,%.6f,%.6f", c.translation().x(), c.translation().y(), c.translation().z());
      std::fprintf(truth_csv, "\n");
    }
    Eigen::Vector2d truth = Eigen::Vector2d::Zero();
    if (previous) truth = (previous->T_field_rig.inverse() * state.T_field_rig).translation().head<2>();
    // Seeded as the tracker does at constant speed.
    const double rate_hz = run.simulation.rig.trigger_rate_hz();
    const tracker::FlowResult r = flow.Update({frame.result.fused_image, grid}, Eigen::Vector2d(o.speed_mps / rate_hz, 0));
    if (previous) {
      ++used;
      if (!r.ok) {
        ++failures;
        if (verbose) std::printf("frame %lld: failed: %s\n", static_cast<long long>(frame.index), r.failure.c_str());
      } else {
        const Eigen::Vector2d e = r.motion.translation_m - truth;
        errors.push_back(e.norm());
        normalised.push_back(std::sqrt(e.dot(r.motion.covariance_m2.inverse() * e)));
        if (verbose)
          std::printf("frame %lld: truth (%.3f, %.3f) mm error (%.3f, %.3f) mm sigma (%.3f, %.3f) mm %d/%d/%d%s\n",
                      static_cast<long long>(frame.index), truth.x() * 1e3, truth.y() * 1e3, e.x() * 1e3, e.y() * 1e3,
                      std::sqrt(r.motion.covariance_m2(0, 0)) * 1e3, std::sqrt(r.motion.covariance_m2(1, 1)) * 1e3,
                      r.inliers, r.tracked, r.patches, r.used_phase_correlation ? " (phase)" : "");
      }
    }
    previous = &state;
  }
  if (truth_csv) std::fclose(truth_csv);
  std::printf("%s %.2f m/s %dx%d: %d pairs, %d failed; error median %.3f mm, p95 %.3f mm, max %.3f mm; "
              "Mahalanobis median %.2f, p95 %.2f\n",
              o.preset.c_str(), o.speed_mps, o.width_px, o.height_px, used, failures, Quantile(errors, 0.5) * 1e3,
              Quantile(errors, 0.95) * 1e3, Quantile(errors, 1.0) * 1e3, Quantile(normalised, 0.5),
              Quantile(normalised, 0.95));
  return 0;
}

int main(int argc, char** argv) {
  return asparagus::RunCommand("tracker_ego_motion_eval", argc, argv, kSpec, kUsage, ParseArgs, Run);
}
