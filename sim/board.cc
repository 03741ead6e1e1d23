#include "sim/board.h"

#include <cmath>
#include <stdexcept>

#include "common/rig.h"
#include "sim/random.h"

namespace asparagus::sim {

std::vector<Eigen::Vector3d> BoardCorners(const Board& b) {
  std::vector<Eigen::Vector3d> corners;
  for (int j = 0; j < b.inner_rows; ++j) {
    for (int i = 0; i < b.inner_cols; ++i) corners.emplace_back(i * b.square_m, j * b.square_m, 0);
  }
  return corners;
}

std::vector<Pose3> BoardPoses(const config::Rig& rig, const Board& board, int count, uint64_t seed,
                              double margin_px) {
  Rng rng(Hash(seed, 0x626f617264ull));
  const std::vector<Eigen::Vector3d> corners = BoardCorners(board);
  const Eigen::Vector3d centre((board.inner_cols - 1) * board.square_m / 2, (board.inner_rows - 1) * board.square_m / 2, 0);
  std::vector<CameraModel> models;
  std::vector<Pose3> T_cam_rig;
  for (const config::Camera& c : rig.camera()) {
    models.push_back(ToCameraModel(c));
    T_cam_rig.push_back(ToPose(c.t_rig_cam()).inverse());
  }
  std::vector<Pose3> poses;
  for (int attempt = 0; static_cast<int>(poses.size()) < count; ++attempt) {
    if (attempt > 10000 + 100 * count) {
      throw std::runtime_error("sim::BoardPoses: cannot place the board inside every camera's view");
    }
    const double yaw = rng.Uniform(-M_PI, M_PI), tilt = rng.Uniform(0, 35) * M_PI / 180;
    const double tilt_axis = rng.Uniform(-M_PI, M_PI);
    // Face up: board z (into the board) points down.
    Eigen::Matrix3d face_up = Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(tilt_axis), std::sin(tilt_axis), 0)).toRotationMatrix() *
                              Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * face_up;
    const Eigen::Vector3d at(rng.Uniform(-0.25, 0.25), rng.Uniform(-0.2, 0.2), rng.Uniform(0.05, 0.3));
    Pose3 T_rig_board = Pose3::Identity();
    T_rig_board.linear() = R;
    T_rig_board.translation() = at - R * centre;
    // Wholly above the ground (outline including the white border).
    bool ok = true;
    for (double bx : {-2.0, board.inner_cols + 1.0}) {
      for (double by : {-2.0, board.inner_rows + 1.0}) {
        if ((T_rig_board * Eigen::Vector3d(bx * board.square_m, by * board.square_m, 0)).z() < 0.01) ok = false;
      }
    }
    for (size_t c = 0; c < models.size() && ok; ++c) {
      for (const Eigen::Vector3d& p : corners) {
        const auto px = models[c].Project(T_cam_rig[c] * (T_rig_board * p));
        if (!px || px->x() < margin_px || px->y() < margin_px || px->x() > models[c].width_px - 1 - margin_px ||
            px->y() > models[c].height_px - 1 - margin_px) {
          ok = false;
          break;
        }
      }
      // The board's face must be toward the camera (its z axis away from the camera).
      const Eigen::Vector3d to_board = T_rig_board * centre - T_cam_rig[c].inverse().translation();
      if (to_board.dot(R.col(2)) <= 0.2 * to_board.norm()) ok = false;
    }
    if (ok) poses.push_back(T_rig_board);
  }
  return poses;
}

}  // namespace asparagus::sim
