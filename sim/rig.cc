#include "sim/rig.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "common/geometry.h"
#include "common/rig.h"

namespace asparagus::sim {

std::string RigOptions::Problems() const {
  std::ostringstream out;
  if (num_cameras < 1 || num_cameras > 16) out << "num_cameras must be 1..16, is " << num_cameras << "\n";
  if (width_px < 16 || height_px < 16) out << "image must be at least 16x16 px, is " << width_px << "x" << height_px << "\n";
  if (!(frame_rate_hz > 0)) out << "frame_rate_hz must be > 0\n";
  if (!(camera_height_m > 0.1)) out << "camera_height_m must be > 0.1 m\n";
  if (!(arc_radius_m >= 0)) out << "arc_radius_m must be >= 0\n";
  if (!(region_length_x_m > 0) || !(region_width_y_m > 0)) out << "ground region must have a positive size\n";
  if (!(resolution_m_per_px > 0)) out << "resolution_m_per_px must be > 0\n";
  if (!(tile_margin_m >= 0 && tile_margin_m <= 1)) out << "tile_margin_m must be in [0, 1]\n";
  if (!(full_view_fraction > 0 && full_view_fraction <= 1)) out << "full_view_fraction must be in (0, 1]\n";
  if (!(harvest_min_m > 0 && harvest_max_m > harvest_min_m)) out << "harvest window must satisfy 0 < min < max\n";
  if (pixel_format == config::PIXEL_FORMAT_UNSPECIFIED) out << "pixel_format must be given\n";
  return out.str();
}

config::Rig DefaultRig(const RigOptions& o) {
  const std::string problems = o.Problems();
  if (!problems.empty()) throw std::invalid_argument("sim::DefaultRig: " + problems);

  // An arc longer than the circle would put cameras on each other (8 at 60 deg: cam6 on cam0,
  // cam7 on cam1, their rays one line), so N * step beyond 360 deg shares the circle evenly.
  const double step_deg = std::min(o.arc_step_deg, 360.0 / o.num_cameras);
  std::vector<Pose3> poses;
  for (int i = 0; i < o.num_cameras; ++i) {
    const double az = (o.arc_center_deg + (i - 0.5 * (o.num_cameras - 1)) * step_deg) * M_PI / 180;
    const Eigen::Vector3d eye(o.arc_radius_m * std::cos(az), o.arc_radius_m * std::sin(az), o.camera_height_m);
    poses.push_back(LookAt(eye, Eigen::Vector3d::Zero()));
  }

  // Largest focal length (same lens everywhere) at which every camera sees the patch's corners and
  // edge midpoints inside the margin; distortion does not depend on the focal length.
  CameraModel unit;
  unit.distortion = {o.k1, o.k2, o.p1, o.p2, o.k3};
  const double hx = 0.5 * o.region_length_x_m, hy = 0.5 * o.region_width_y_m;
  const double fx = hx * o.full_view_fraction, fy = hy * o.full_view_fraction;
  const double half_w = 0.5 * (o.width_px - 1) * (1 - o.margin_px_fraction);
  const double half_h = 0.5 * (o.height_px - 1) * (1 - o.margin_px_fraction);
  double f = 1e9;
  for (const Pose3& T_rig_cam : poses) {
    for (int ix = -2; ix <= 2; ++ix) {
      for (int iy = -2; iy <= 2; ++iy) {
        const Eigen::Vector3d p_cam = T_rig_cam.inverse() * Eigen::Vector3d(ix * fx / 2, iy * fy / 2, 0);
        if (p_cam.z() <= 0) throw std::invalid_argument("sim::DefaultRig: ground patch is behind a camera");
        const Eigen::Vector2d d = unit.Distort(p_cam.head<2>() / p_cam.z());
        if (std::abs(d.x()) > 1e-12) f = std::min(f, half_w / std::abs(d.x()));
        if (std::abs(d.y()) > 1e-12) f = std::min(f, half_h / std::abs(d.y()));
      }
    }
  }
  f = std::floor(f);  // a round number reads better in rig.pbtxt

  config::Rig rig;
  for (int i = 0; i < o.num_cameras; ++i) {
    config::Camera* cam = rig.add_camera();
    cam->set_id(o.id_prefix + std::to_string(i));
    cam->mutable_dataset()->set_path(o.dataset_path);
    cam->mutable_dataset()->set_realtime(true);
    cam->set_width_px(o.width_px);
    cam->set_height_px(o.height_px);
    cam->set_pixel_format(o.pixel_format);
    config::Intrinsics* k = cam->mutable_intrinsics();
    k->set_fx_px(f);
    k->set_fy_px(f);
    k->set_cx_px(0.5 * (o.width_px - 1));
    k->set_cy_px(0.5 * (o.height_px - 1));
    for (double d : {o.k1, o.k2, o.p1, o.p2, o.k3}) k->add_distortion(d);
    *cam->mutable_t_rig_cam() = ToConfigPose(poses[i]);
  }
  config::GroundRegion* g = rig.mutable_ground_region();
  g->set_x_min_m(-hx);
  g->set_x_max_m(hx);
  g->set_y_min_m(-hy);
  g->set_y_max_m(hy);
  g->set_resolution_m_per_px(o.resolution_m_per_px);
  g->set_tile_margin_m(o.tile_margin_m);
  rig.mutable_harvest_window()->set_min_height_m(o.harvest_min_m);
  rig.mutable_harvest_window()->set_max_height_m(o.harvest_max_m);
  rig.mutable_cutter()->set_x_m(o.cutter_x_m);
  rig.mutable_cutter()->set_cut_height_m(o.cut_height_m);
  rig.mutable_cutter()->set_cycle_time_s(o.cycle_time_s);
  rig.set_trigger_rate_hz(o.frame_rate_hz);
  return rig;
}

}  // namespace asparagus::sim
