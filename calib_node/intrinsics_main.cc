// calib_intrinsics: a camera's intrinsics and distortion from chessboard images, written into a
// rig config.
//   calib_intrinsics --rig rig.pbtxt --camera cam0 --board 9x6 --square-m 0.025 --out new.pbtxt
//                    [--k3] image1.png image2.png ...
#include <google/protobuf/text_format.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calib_node/intrinsics.h"
#include "common/config.h"
#include "common/rig.h"

int main(int argc, char** argv) {
  using namespace asparagus;
  std::string rig_path, camera_id, out_path, board_text = "9x6";
  double square_m = 0.025;
  calib::IntrinsicsOptions intrinsics_options;
  std::vector<std::string> image_paths;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "calib_intrinsics: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--rig") rig_path = value();
    else if (arg == "--camera") camera_id = value();
    else if (arg == "--out") out_path = value();
    else if (arg == "--board") board_text = value();
    else if (arg == "--square-m") square_m = std::stod(value());
    else if (arg == "--k3") intrinsics_options.estimate_k3 = true;
    else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "calib_intrinsics: unknown option " << arg << "\n";
      return 2;
    } else image_paths.push_back(arg);
  }
  if (rig_path.empty() || camera_id.empty() || out_path.empty() || image_paths.empty()) {
    std::cerr << "usage: calib_intrinsics --rig rig.pbtxt --camera ID --out out.pbtxt "
                 "[--board COLSxROWS (inner corners, default 9x6)] [--square-m 0.025] [--k3 (estimate k3; "
                 "default k3 = 0)] images...\n";
    return 2;
  }
  calib::Chessboard board;
  board.square_m = square_m;
  if (std::sscanf(board_text.c_str(), "%dx%d", &board.inner_cols, &board.inner_rows) != 2 ||
      board.inner_cols < 2 || board.inner_rows < 2 || square_m <= 0) {
    std::cerr << "calib_intrinsics: bad board '" << board_text << "' or square " << square_m << "\n";
    return 2;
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
    std::string text;
    google::protobuf::TextFormat::PrintToString(rig, &text);
    std::ofstream out(out_path);
    if (!(out << text)) {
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
