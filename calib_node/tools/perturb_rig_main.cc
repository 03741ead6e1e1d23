// calib_perturb_rig: a rig config as a field deployment starts from, for end-to-end checks of the
// online calibration: every camera's T_rig_cam displaced by `--rotation-deg` about a random axis
// and `--translation-m` in a random direction (seeded), with the in-ground mean of the
// displacements removed (the rig origin is defined by the camera cluster as the drawing places it).
// The same displacement as calib_sim_test's starts for the same seed. With `--baseline A,B` it
// also prints the distance between the optical centres of cameras A and B in the input rig (what a
// tape measure on the real rig gives: calib_node's `baseline_m`). --help for the options.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "calib_node/tools/write_rig.h"
#include "common/command_line.h"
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

constexpr const char* kUsage =
    "usage: calib_perturb_rig --rig rig.pbtxt --out perturbed.pbtxt [--rotation-deg 1.5] [--translation-m 0.01]\n"
    "                         [--seed 1] [--baseline CAM_A,CAM_B]\n"
    "  Every camera displaced by --rotation-deg about a random axis and --translation-m in a random\n"
    "  direction (seeded); --baseline prints the distance between two cameras' optical centres.\n";

struct Args {
  std::string rig_path, out_path, baseline;
  double rotation_deg = 1.5, translation_m = 0.01;
  long seed = 1;
};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.rig_path = c.Text("--rig"), a.out_path = c.Text("--out"), a.baseline = c.Text("--baseline");
  a.rotation_deg = c.Number("--rotation-deg", a.rotation_deg), a.translation_m = c.Number("--translation-m", a.translation_m);
  a.seed = c.Integer("--seed", a.seed, 0);
  if (a.rig_path.empty() || a.out_path.empty()) throw UsageError("--rig and --out are required");
  if (a.rotation_deg < 0 || a.translation_m < 0) throw UsageError("--rotation-deg and --translation-m must not be negative");
  return a;
}

int Run(const Args& args) {
  const std::string &rig_path = args.rig_path, &out_path = args.out_path, &baseline = args.baseline;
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
    const config::Rig out = PerturbedRig(truth, args.rotation_deg, args.translation_m, static_cast<uint32_t>(args.seed));
    if (!calib::tools::WriteRig(out, out_path)) {
      std::cerr << "calib_perturb_rig: cannot write " << out_path << "\n";
      return 1;
    }
  } catch (const ConfigError& e) {
    std::cerr << "calib_perturb_rig: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const CommandSpec spec{{"--rig", "--out", "--rotation-deg", "--translation-m", "--seed", "--baseline"}};
  return RunCommand("calib_perturb_rig", argc, argv, spec, kUsage, ParseArgs, Run);
}
