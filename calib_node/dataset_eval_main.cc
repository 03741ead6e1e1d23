// calib_dataset_eval: the online calibration on a simulator dataset (sim_render's output, the
// main job's bed), offline and against the dataset's truth: features extracted from its PNGs as
// camera_node does (demosaic, grey, ExtractFeatures with the deployed options), fed to the
// calibrator from the true rig displaced as calib_perturb_rig does (one run per seed). With
// --compare FILE, compares a persisted calibration (calib_node's state file) with the truth
// instead.
//
//   calib_dataset_eval --dataset DIR [--calib-config deploy/config/calib_node.pbtxt] [--write PREFIX]
//                      [--instants 8] [--step 11] [--first 0[,F2...]] [--seeds 1,2,3] [--baseline-m B]
//
// --instants per solve, every --step frames from frame --first; a list of firsts gives successive
// solves (averaged as the config's average_solves says), each one's result printed. --write
// PREFIX saves each start's last calibration as calib_node's state file PREFIX<seed>.pbtxt (for
// fusion_sim_eval --calibration).
//   calib_dataset_eval --dataset DIR --compare calibration.pbtxt [--rig the rig it was made for]
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibrator.h"
#include "camera_node/camera_node_config.pb.h"
#include "camera_node/decode.h"
#include "common/config.h"
#include "common/rig.h"

namespace {

using namespace asparagus;
using namespace asparagus::calib;
constexpr double kDeg = M_PI / 180;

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

}  // namespace

int main(int argc, char** argv) {
  std::string dataset, calib_config = ASPARAGUS_SOURCE_DIR "/deploy/config/calib_node.pbtxt", compare, rig_path;
  std::string seeds_text = "1,2,3", write_prefix;
  int instants = 8, step = 11, first = 0;
  std::string firsts_text = "0";
  double baseline_m = -1;
  for (int i = 1; i < argc; i += 2) {
    const std::string k = argv[i];
    if (i + 1 >= argc) {
      std::cerr << "calib_dataset_eval: " << k << " needs a value\n";
      return 2;
    }
    const std::string v = argv[i + 1];
    if (k == "--dataset") dataset = v;
    else if (k == "--calib-config") calib_config = v;
    else if (k == "--compare") compare = v;
    else if (k == "--rig") rig_path = v;
    else if (k == "--instants") instants = std::atoi(v.c_str());
    else if (k == "--step") step = std::atoi(v.c_str());
    else if (k == "--first") { firsts_text = v; first = std::atoi(v.c_str()); }
    else if (k == "--seeds") seeds_text = v;
    else if (k == "--baseline-m") baseline_m = std::atof(v.c_str());
    else if (k == "--write") write_prefix = v;
    else {
      std::cerr << "calib_dataset_eval: unknown option " << k << "\n";
      return 2;
    }
  }
  if (dataset.empty() || instants < 2 || step < 1 || first < 0) {
    std::cerr << "usage: calib_dataset_eval --dataset DIR [--calib-config calib_node.pbtxt] [--instants 8] "
                 "[--step 11] [--first 0[,F2...]] [--seeds 1,2,3] [--baseline-m B] | --compare calibration.pbtxt [--rig rig.pbtxt]\n";
    return 2;
  }
  try {
    const config::Rig truth = LoadRig(dataset + "/rig.pbtxt");
    if (!compare.empty()) {
      const config::Rig rig = rig_path.empty() ? truth : LoadRig(rig_path);
      const Result<Calibration> c = LoadCalibration(Slurp(compare), compare, rig);
      if (!c.ok()) throw ConfigError(c.reason());
      PrintErrors(compare + " (version " + std::to_string(c.value().version) + ")", c.value(), truth);
      return 0;
    }
    config::CalibSolveOptions options = LoadConfig<config::CalibNodeConfig>(calib_config).solve();
    options.set_instants_per_solve(static_cast<uint32_t>(instants));
    // The measured baseline: by default the truth's (a tape measure on the real rig).
    const Pose3 a = ToPose(truth.camera(0).t_rig_cam()), b = ToPose(truth.camera(truth.camera_size() - 1).t_rig_cam());
    options.set_baseline_m(baseline_m > 0 ? baseline_m : (a.translation() - b.translation()).norm());
    options.set_scale_camera_a(truth.camera(0).id());
    options.set_scale_camera_b(truth.camera(truth.camera_size() - 1).id());
    // Features as camera_node extracts them (deploy/config/camera_node.pbtxt's options).
    const auto camera_config = LoadConfig<config::CameraNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/camera_node.pbtxt");
    std::vector<TimeNs> stamps;
    {
      std::ifstream csv(dataset + "/frames.csv");
      std::string line;
      std::getline(csv, line);
      while (std::getline(csv, line)) stamps.push_back(std::stoll(line.substr(line.find(',') + 1)));
    }
    std::vector<std::vector<InstantFeatures>> stretches;
    std::stringstream firsts(firsts_text);
    std::string first_text;
    while (std::getline(firsts, first_text, ',')) {
      first = std::stoi(first_text);
      std::vector<InstantFeatures> features;
      for (int k = 0; k < instants; ++k) {
        const int frame = first + k * step;
        if (frame >= static_cast<int>(stamps.size())) throw ConfigError("dataset has only " + std::to_string(stamps.size()) + " frames");
        InstantFeatures instant;
        instant.stamp_ns = stamps[static_cast<size_t>(frame)];
        for (const config::Camera& cam : truth.camera()) {
          char name[32];
          std::snprintf(name, sizeof name, "/%06d.png", frame);
          camera::Frame f;
          f.camera_id = cam.id();
          f.trigger_stamp_ns = instant.stamp_ns;
          f.pixel_format = cam.pixel_format();
          f.raw = cv::imread(dataset + "/" + cam.id() + name, cv::IMREAD_UNCHANGED);
          if (f.raw.empty()) continue;  // a dropped frame
          if (f.raw.channels() == 3) cv::cvtColor(f.raw, f.raw, cv::COLOR_BGR2RGB);
          cv::Mat grey;
          cv::cvtColor(camera::DecodeRgb(f), grey, cv::COLOR_RGB2GRAY);
          instant.cameras.push_back(ExtractFeatures(grey, cam.id(), instant.stamp_ns, camera_config.features()));
        }
        features.push_back(std::move(instant));
      }
      stretches.push_back(std::move(features));
    }
    std::stringstream seeds(seeds_text);
    std::string seed;
    while (std::getline(seeds, seed, ',')) {
      const uint32_t s = static_cast<uint32_t>(std::stoul(seed));
      Calibrator calibrator(s == 0 ? truth : PerturbedRig(truth, 1.5, 0.01, s), options);
      for (const auto& features : stretches) {
        Update last;
        for (const InstantFeatures& i : features) last = calibrator.AddInstant(i);
        std::printf("start %u: %s\n", s, last.message.c_str());
        if (last.kind == Update::Kind::kAccepted) {
          PrintErrors("start " + seed + " version " + std::to_string(calibrator.current().version), calibrator.current(), truth);
        }
      }
      if (!write_prefix.empty()) {
        const std::string path = write_prefix + seed + ".pbtxt";
        std::ofstream out(path);
        out << SaveCalibration(calibrator.current());
        if (!out) throw std::runtime_error("--write: cannot write " + path);
        std::printf("start %u: version %u written to %s\n", s, calibrator.current().version, path.c_str());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "calib_dataset_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
