// calib_perturb_rig: a rig config as a field deployment starts from, for end-to-end checks of the
// online calibration: every camera's T_rig_cam displaced by `--rotation-deg` about a random axis
// and `--translation-m` in a random direction (seeded), with the in-ground mean of the
// displacements removed (the rig origin is defined by the camera cluster as the drawing places it).
// The same displacement as calib_sim_test's starts for the same seed. With `--baseline A,B` it
// also prints the distance between the optical centres of cameras A and B in the input rig (what a
// tape measure on the real rig gives: calib_node's `baseline_m`).
#include <google/protobuf/text_format.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "common/config.h"
#include "common/rig.h"

namespace {

using namespace asparagus;

int Index(const config::Rig& rig, const std::string& id) {
  for (int i = 0; i < rig.camera_size(); ++i) {
    if (rig.camera(i).id() == id) return i;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string rig_path, out_path, baseline;
  double rotation_deg = 1.5, translation_m = 0.01;
  unsigned long seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "calib_perturb_rig: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (arg == "--rig") rig_path = value();
      else if (arg == "--out") out_path = value();
      else if (arg == "--rotation-deg") rotation_deg = std::stod(value());
      else if (arg == "--translation-m") translation_m = std::stod(value());
      else if (arg == "--seed") seed = std::stoul(value());
      else if (arg == "--baseline") baseline = value();
      else {
        std::cerr << "calib_perturb_rig: unknown option " << arg << "\n";
        return 2;
      }
    } catch (const std::exception&) {
      std::cerr << "calib_perturb_rig: bad number for " << arg << "\n";
      return 2;
    }
  }
  if (rig_path.empty() || out_path.empty() || rotation_deg < 0 || translation_m < 0) {
    std::cerr << "usage: calib_perturb_rig --rig rig.pbtxt --out perturbed.pbtxt [--rotation-deg 1.5] "
                 "[--translation-m 0.01] [--seed 1] [--baseline CAM_A,CAM_B]\n";
    return 2;
  }
  try {
    const config::Rig truth = LoadRig(rig_path);
    if (!baseline.empty()) {
      const size_t comma = baseline.find(',');
      const int a = comma == std::string::npos ? -1 : Index(truth, baseline.substr(0, comma));
      const int b = comma == std::string::npos ? -1 : Index(truth, baseline.substr(comma + 1));
      if (a < 0 || b < 0 || a == b) {
        std::cerr << "calib_perturb_rig: --baseline '" << baseline << "' must name two cameras of " << rig_path << "\n";
        return 2;
      }
      std::printf("baseline_m %.6f\n", (ToPose(truth.camera(a).t_rig_cam()).translation() -
                                        ToPose(truth.camera(b).t_rig_cam()).translation()).norm());
    }
    const config::Rig out = PerturbedRig(truth, rotation_deg, translation_m, static_cast<uint32_t>(seed));
    std::string text;
    google::protobuf::TextFormat::PrintToString(out, &text);
    std::ofstream file(out_path);
    if (!(file << text)) {
      std::cerr << "calib_perturb_rig: cannot write " << out_path << "\n";
      return 1;
    }
  } catch (const ConfigError& e) {
    std::cerr << "calib_perturb_rig: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
