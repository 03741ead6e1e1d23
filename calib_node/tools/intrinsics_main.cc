// calib_intrinsics: a camera's intrinsics and distortion from chessboard images, written into a
// rig config (--help for the options).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calib_node/intrinsics.h"
#include "calib_node/tools/write_rig.h"
#include "common/command_line.h"
#include "common/config.h"
#include "common/rig.h"

namespace {

using namespace asparagus;

constexpr const char* kUsage =
    "usage: calib_intrinsics --rig rig.pbtxt --camera ID --out out.pbtxt [--board COLSxROWS] [--square-m 0.025]\n"
    "                        [--k3] image1.png image2.png ...\n"
    "  --board: the chessboard's inner corners (default 9x6); --square-m: a square's side, metres;\n"
    "  --k3: estimate k3 too (default k3 = 0). Writes the camera's intrinsics and image size into a\n"
    "  copy of the rig config.\n";

struct Args {
  std::string rig_path, camera_id, out_path;
  calib::Chessboard board;
  calib::IntrinsicsOptions intrinsics_options;
  std::vector<std::string> image_paths;
};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.rig_path = c.Text("--rig"), a.camera_id = c.Text("--camera"), a.out_path = c.Text("--out");
  const std::string board_text = c.Text("--board", "9x6");
  a.board.square_m = c.Number("--square-m", 0.025);
  a.intrinsics_options.estimate_k3 = c.Has("--k3");
  a.image_paths = c.positional();
  if (a.rig_path.empty() || a.camera_id.empty() || a.out_path.empty() || a.image_paths.empty()) {
    throw UsageError("--rig, --camera, --out and at least one image are required");
  }
  if (std::sscanf(board_text.c_str(), "%dx%d", &a.board.inner_cols, &a.board.inner_rows) != 2 ||
      a.board.inner_cols < 2 || a.board.inner_rows < 2 || a.board.square_m <= 0) {
    throw UsageError("bad board '" + board_text + "' or square " + c.Text("--square-m", "0.025"));
  }
  return a;
}

int Run(const Args& a) {
  const std::string &rig_path = a.rig_path, &camera_id = a.camera_id, &out_path = a.out_path;
  const calib::Chessboard& board = a.board;
  const calib::IntrinsicsOptions& intrinsics_options = a.intrinsics_options;
  const std::vector<std::string>& image_paths = a.image_paths;
  try {
    config::Rig rig = LoadRig(rig_path);
    std::vector<cv::Mat> images;
    for (const std::string& path : image_paths) {
      cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (image.empty()) {
        std::cerr << "calib_intrinsics: cannot read image " << path << "\n";
        return 1;
      }
      images.push_back(image);
    }
    const auto estimate = calib::EstimateIntrinsics(images, board, intrinsics_options);
    if (!estimate.ok()) {
      std::cerr << "calib_intrinsics: " << estimate.reason() << "\n";
      return 1;
    }
    if (!calib::WriteIntrinsics(estimate.value(), camera_id, &rig)) {
      std::cerr << "calib_intrinsics: rig " << rig_path << " has no camera '" << camera_id << "'\n";
      return 1;
    }
    if (!calib::tools::WriteRig(rig, out_path)) {
      std::cerr << "calib_intrinsics: cannot write " << out_path << "\n";
      return 1;
    }
    const CameraModel& m = estimate.value().model;
    std::printf("%s: %d of %zu views, RMS %.3f px; fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f "
                "p1 %.5f p2 %.5f k3 %.4f\n",
                camera_id.c_str(), estimate.value().views_used, images.size(), estimate.value().rms_px,
                m.fx_px, m.fy_px, m.cx_px, m.cy_px, m.distortion[0], m.distortion[1],
                m.distortion[2], m.distortion[3], m.distortion[4]);
  } catch (const ConfigError& e) {
    std::cerr << "calib_intrinsics: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const CommandSpec spec{{"--rig", "--camera", "--out", "--board", "--square-m"}, {"--k3"}, true};
  return RunCommand("calib_intrinsics", argc, argv, spec, kUsage, ParseArgs, Run);
}
