// calib_intrinsics: a camera's intrinsics and distortion from chessboard images, written into a
// rig config (--help for the options).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calib_node/intrinsics.h"
#include "calib_node/tools/args.h"
#include "calib_node/tools/write_rig.h"
#include "common/config.h"
#include "common/rig.h"

namespace {

constexpr const char* kUsage =
    "usage: calib_intrinsics --rig rig.pbtxt --camera ID --out out.pbtxt [--board COLSxROWS] [--square-m 0.025]\n"
    "                        [--k3] image1.png image2.png ...\n"
    "  --board: the chessboard's inner corners (default 9x6); --square-m: a square's side, metres;\n"
    "  --k3: estimate k3 too (default k3 = 0). Writes the camera's intrinsics and image size into a\n"
    "  copy of the rig config.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace asparagus;
  const calib::tools::Args args(argc, argv, "calib_intrinsics", kUsage, {"--rig", "--camera", "--out", "--board", "--square-m"},
                                {"--k3"}, true);
  const std::string rig_path = args.Text("--rig"), camera_id = args.Text("--camera"), out_path = args.Text("--out");
  const std::string board_text = args.Text("--board", "9x6");
  const double square_m = args.Number("--square-m", 0.025);
  calib::IntrinsicsOptions intrinsics_options;
  intrinsics_options.estimate_k3 = args.Has("--k3");
  const std::vector<std::string>& image_paths = args.positional();
  if (rig_path.empty() || camera_id.empty() || out_path.empty() || image_paths.empty()) {
    args.Fail("--rig, --camera, --out and at least one image are required");
  }
  calib::Chessboard board;
  board.square_m = square_m;
  if (std::sscanf(board_text.c_str(), "%dx%d", &board.inner_cols, &board.inner_rows) != 2 ||
      board.inner_cols < 2 || board.inner_rows < 2 || square_m <= 0) {
    args.Fail("bad board '" + board_text + "' or square " + args.Text("--square-m", "0.025"));
  }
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
