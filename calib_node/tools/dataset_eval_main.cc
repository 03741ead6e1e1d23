// calib_dataset_eval: the online calibration on a dataset in sim/README.md's format (sim_render's,
// the main job's bed, or any other renderer's or recording's), offline and against its truth:
// features extracted from its frames as camera_node does (demosaic, grey, ExtractFeatures with the
// deployed options), fed to the calibrator from the true rig displaced as calib_perturb_rig does
// (one run per seed). With --compare FILE, compares a persisted calibration (calib_node's state
// file) with the truth instead.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibrator.h"
#include "camera_node/camera_node_config.pb.h"
#include "common/command_line.h"
#include "common/frame_decode.h"
#include "common/config.h"
#include "common/rig.h"
#include "sim/dataset.h"

namespace {

using namespace asparagus;
using namespace asparagus::calib;
constexpr double kDeg = M_PI / 180;

constexpr const char* kUsage =
    "usage: calib_dataset_eval --dataset DIR [--calib-config calib_node.pbtxt] [--instants 8] [--step 11]\n"
    "                          [--first 0[,F2...]] [--seeds 1,2,3] [--baseline-m B] [--write PREFIX]\n"
    "       calib_dataset_eval --dataset DIR --compare calibration.pbtxt [--rig rig.pbtxt]\n"
    "  --instants per solve, one every --step frames (rows of frames.csv) from row --first; a list of\n"
    "  firsts gives successive solves (averaged as the config's average_solves says), each one's\n"
    "  errors printed. --seeds: the starts (0: the true rig). --baseline-m: the measured cam0-last\n"
    "  camera baseline (default the truth's). --write PREFIX saves each start's last calibration as\n"
    "  calib_node's state file PREFIX<seed>.pbtxt. --compare: a state file against the truth, --rig\n"
    "  the rig it was made for (default the dataset's).\n";

// Worst camera: position, orientation; the ground as each camera sees it (true: z = 0 of the
// truth's rig frame): normal angle and height difference.
void PrintErrors(const std::string& what, const Calibration& c, const config::Rig& truth) {
  double dp_max = 0, dr_max = 0, dn_max = 0, dh_max = 0;
  for (const config::Camera& cam : truth.camera()) {
    const Pose3 T_true = ToPose(cam.t_rig_cam());
    const CameraPose* est = c.Find(cam.id());
    if (!est) {
      std::printf("%s: no camera '%s'\n", what.c_str(), cam.id().c_str());
      return;
    }
    const auto [dp, dr] = PoseDifference(est->T_rig_cam, T_true);
    const Eigen::Vector3d n_true = T_true.linear().transpose() * Eigen::Vector3d::UnitZ();
    const GroundPlane& g = c.ground_plane;
    const Eigen::Vector3d n_rig = Eigen::Vector3d(-g.a, -g.b, 1).normalized();
    const Eigen::Vector3d n_est = est->T_rig_cam.linear().transpose() * n_rig;
    const double dh = n_rig.dot(est->T_rig_cam.translation()) - g.c * n_rig.z() - T_true.translation().z();
    const double dn = std::acos(std::clamp(n_true.dot(n_est), -1.0, 1.0));
    std::printf("  %s: position %.3f mm, orientation %.4f deg, ground normal %.4f deg, height %+.3f mm\n",
                cam.id().c_str(), dp * 1e3, dr / kDeg, dn / kDeg, dh * 1e3);
    dp_max = std::max(dp_max, dp);
    dr_max = std::max(dr_max, dr);
    dn_max = std::max(dn_max, dn);
    dh_max = std::max(dh_max, std::abs(dh));
  }
  std::printf("%s: worst camera: position %.3f mm, orientation %.4f deg, ground normal %.4f deg, height %.3f mm\n",
              what.c_str(), dp_max * 1e3, dr_max / kDeg, dn_max / kDeg, dh_max * 1e3);
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The dataset's features at `row` (of frames.csv) as camera_node extracts them.
InstantFeatures FeaturesAt(const sim::Dataset& dataset, size_t row, const config::CalibFeatureOptions& options) {
  InstantFeatures instant;
  instant.stamp_ns = dataset.rows[row].trigger_stamp_ns;
  for (int c = 0; c < dataset.rig.camera_size(); ++c) {
    const config::Camera& cam = dataset.rig.camera(c);
    Frame f;
    f.camera_id = cam.id();
    f.trigger_stamp_ns = instant.stamp_ns;
    f.pixel_format = cam.pixel_format();
    f.raw = sim::ReadFrameImage(dataset, c, dataset.rows[row].frame_index);
    if (f.raw.empty()) continue;  // a dropped frame
    cv::Mat grey;
    cv::cvtColor(DecodeRgb(f), grey, cv::COLOR_RGB2GRAY);
    instant.cameras.push_back(ExtractFeatures(grey, cam.id(), instant.stamp_ns, options));
  }
  return instant;
}

// The solve options of the config, with the truth's first and last cameras as the scale cameras
// and their true (or the given) baseline: a tape measure on the real rig.
config::CalibSolveOptions SolveOptions(const CommandLine& args, const config::Rig& truth) {
  const std::string path = args.Text("--calib-config", ASPARAGUS_SOURCE_DIR "/deploy/config/calib_node.pbtxt");
  config::CalibSolveOptions options = LoadConfig<config::CalibNodeConfig>(path).solve();
  options.set_instants_per_solve(static_cast<uint32_t>(args.Integer("--instants", 8, 2)));
  const config::Camera& a = truth.camera(0);
  const config::Camera& b = truth.camera(truth.camera_size() - 1);
  const double baseline_m = args.Number("--baseline-m", -1);
  options.set_baseline_m(baseline_m > 0 ? baseline_m
                                        : (ToPose(a.t_rig_cam()).translation() - ToPose(b.t_rig_cam()).translation()).norm());
  options.set_scale_camera_a(a.id());
  options.set_scale_camera_b(b.id());
  return options;
}

// One stretch of instants per first row.
std::vector<std::vector<InstantFeatures>> Stretches(const CommandLine& args, const sim::Dataset& dataset, int instants) {
  const auto camera_config =
      LoadConfig<config::CameraNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/camera_node.pbtxt");
  const long step = args.Integer("--step", 11, 1);
  std::vector<std::vector<InstantFeatures>> stretches;
  for (long first : args.Integers("--first", "0", 0)) {
    std::vector<InstantFeatures> features;
    for (int k = 0; k < instants; ++k) {
      const size_t row = static_cast<size_t>(first + k * step);
      if (row >= dataset.rows.size()) throw ConfigError("dataset has only " + std::to_string(dataset.rows.size()) + " frames");
      features.push_back(FeaturesAt(dataset, row, camera_config.features()));
    }
    stretches.push_back(std::move(features));
  }
  return stretches;
}

void Calibrate(const CommandLine& args, const sim::Dataset& dataset) {
  const config::Rig& truth = dataset.rig;
  if (truth.camera_size() < 2) throw ConfigError(dataset.dir + "/rig.pbtxt: a solve needs two cameras or more");
  const config::CalibSolveOptions options = SolveOptions(args, truth);
  const auto stretches = Stretches(args, dataset, static_cast<int>(options.instants_per_solve()));
  const std::string write_prefix = args.Text("--write");
  for (long seed : args.Integers("--seeds", "1,2,3", 0)) {
    const uint32_t s = static_cast<uint32_t>(seed);
    Calibrator calibrator(s == 0 ? truth : PerturbedRig(truth, 1.5, 0.01, s), options);
    for (const auto& features : stretches) {
      Update last;
      for (const InstantFeatures& i : features) last = calibrator.AddInstant(i);
      std::printf("start %u: %s\n", s, last.message.c_str());
      if (last.kind == Update::Kind::kAccepted) {
        PrintErrors("start " + std::to_string(s) + " version " + std::to_string(calibrator.current().version),
                    calibrator.current(), truth);
      }
    }
    if (write_prefix.empty()) continue;
    const std::string path = write_prefix + std::to_string(s) + ".pbtxt";
    std::ofstream out(path);
    out << SaveCalibration(calibrator.current());
    if (!out) throw std::runtime_error("--write: cannot write " + path);
    std::printf("start %u: version %u written to %s\n", s, calibrator.current().version, path.c_str());
  }
}

void Compare(const CommandLine& args, const sim::Dataset& dataset) {
  const std::string path = args.Text("--compare");
  const config::Rig rig = args.Has("--rig") ? LoadRig(args.Text("--rig")) : dataset.rig;
  const Result<Calibration> c = LoadCalibration(Slurp(path), path, rig);
  if (!c.ok()) throw ConfigError(c.reason());
  PrintErrors(path + " (version " + std::to_string(c.value().version) + ")", c.value(), dataset.rig);
}

// The numbers are checked here, before the slow part.
CommandLine CheckArgs(const CommandLine& args) {
  args.Required("--dataset");
  args.Integer("--instants", 8, 2);
  args.Integer("--step", 11, 1);
  args.Integers("--first", "0", 0);
  args.Integers("--seeds", "1,2,3", 0);
  args.Number("--baseline-m", -1);
  return args;
}

int Run(const CommandLine& args) {
  try {
    const sim::Dataset dataset = sim::ReadDataset(args.Text("--dataset"));
    if (args.Has("--compare")) {
      Compare(args, dataset);
    } else {
      Calibrate(args, dataset);
    }
  } catch (const std::exception& e) {
    std::cerr << "calib_dataset_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const CommandSpec spec{{"--dataset", "--calib-config", "--compare", "--rig", "--instants", "--step", "--first",
                          "--seeds", "--baseline-m", "--write"}};
  return RunCommand("calib_dataset_eval", argc, argv, spec, kUsage, CheckArgs, Run);
}
