#include "calib_node/calibration.h"

#include <Eigen/Geometry>

#include <cmath>
#include <set>
#include <stdexcept>

#include <google/protobuf/text_format.h>

#include "calib_node/calibration.pb.h"
#include "common/config.h"
#include "common/rig.h"

namespace asparagus::calib {

const CameraPose* Calibration::Find(const std::string& camera_id) const {
  for (const CameraPose& c : cameras) {
    if (c.camera_id == camera_id) return &c;
  }
  return nullptr;
}

Calibration NominalCalibration(const config::Rig& rig) {
  Calibration out;
  for (const config::Camera& camera : rig.camera()) {
    CameraPose pose;
    pose.camera_id = camera.id();
    pose.T_rig_cam = ToPose(camera.t_rig_cam());
    out.cameras.push_back(pose);
  }
  return out;
}

RigCalibration ToRigCalibration(const Calibration& c, const config::Rig& rig, TimeNs apply_from_ns) {
  RigCalibration out;
  out.version = c.version;
  out.stamp_ns = c.stamp_ns;
  out.apply_from_ns = apply_from_ns;
  for (const config::Camera& camera : rig.camera()) {
    const CameraPose* pose = c.Find(camera.id());
    if (pose == nullptr) throw std::invalid_argument("ToRigCalibration: no pose of rig camera '" + camera.id() + "'");
    CameraCalibration cal;
    cal.camera_id = camera.id();
    cal.model = ToCameraModel(camera);
    cal.T_rig_cam = pose->T_rig_cam;
    cal.calibration_version = c.version;
    cal.reprojection_rms_px = pose->reprojection_rms_px;
    out.cameras.push_back(cal);
  }
  out.ground_plane_rig = {c.ground_plane.a, c.ground_plane.b, c.ground_plane.c, c.quality.plane_residual_mm * 1e-3,
                          static_cast<uint32_t>(c.quality.ground_points)};
  out.reprojection_rms_px = c.quality.reprojection_rms_px;
  return out;
}

std::string SaveCalibration(const Calibration& c) {
  asparagus::calib::proto::Calibration msg;
  msg.set_version(c.version);
  msg.set_stamp_ns(c.stamp_ns);
  for (const CameraPose& camera : c.cameras) {
    auto* out = msg.add_camera();
    out->set_camera_id(camera.camera_id);
    *out->mutable_t_rig_cam() = ToConfigPose(camera.T_rig_cam);
    out->set_reprojection_rms_px(camera.reprojection_rms_px);
    out->set_observations(static_cast<uint32_t>(camera.observations));
  }
  msg.mutable_ground_plane()->set_a(c.ground_plane.a);
  msg.mutable_ground_plane()->set_b(c.ground_plane.b);
  msg.mutable_ground_plane()->set_c(c.ground_plane.c);
  auto* q = msg.mutable_quality();
  q->set_reprojection_rms_px(c.quality.reprojection_rms_px);
  q->set_plane_residual_mm(c.quality.plane_residual_mm);
  q->set_points_used(static_cast<uint32_t>(c.quality.points_used));
  q->set_ground_points(static_cast<uint32_t>(c.quality.ground_points));
  std::string text;
  google::protobuf::TextFormat::PrintToString(msg, &text);
  return text;
}

Result<Calibration> LoadCalibration(const std::string& text, const std::string& source,
                                    const config::Rig& rig) {
  asparagus::calib::proto::Calibration msg;
  try {
    ParseConfig(text, source, &msg, [&](ConfigProblems& problems) {
      std::set<std::string> seen;
      for (const auto& camera : msg.camera()) {
        if (!seen.insert(camera.camera_id()).second) {
          problems.Add(camera, "camera_id", "camera '" + camera.camera_id() + "' appears twice");
        }
        bool known = false;
        for (const auto& rc : rig.camera()) known = known || rc.id() == camera.camera_id();
        if (!known) {
          problems.Add(camera, "camera_id", "camera '" + camera.camera_id() + "' is not in the rig");
        }
        const auto& r = camera.t_rig_cam().rotation();
        const double norm = std::sqrt(r.w() * r.w() + r.x() * r.x() + r.y() * r.y() + r.z() * r.z());
        if (std::abs(norm - 1) > 1e-6) {
          problems.Add(camera.t_rig_cam(), "rotation", "quaternion is not of unit norm");
        }
      }
      for (const auto& rc : rig.camera()) {
        if (!seen.count(rc.id())) {
          problems.Add(msg, "camera", "rig camera '" + rc.id() + "' is missing");
        }
      }
    });
  } catch (const ConfigError& e) {
    return Result<Calibration>::Failure(e.what());
  }
  Calibration c;
  c.version = msg.version();
  c.stamp_ns = msg.stamp_ns();
  for (const auto& camera : msg.camera()) {
    c.cameras.push_back({camera.camera_id(), ToPose(camera.t_rig_cam()),
                         camera.reprojection_rms_px(), static_cast<int>(camera.observations())});
  }
  c.ground_plane = {msg.ground_plane().a(), msg.ground_plane().b(), msg.ground_plane().c()};
  c.quality = {msg.quality().reprojection_rms_px(), msg.quality().plane_residual_mm(),
               static_cast<int>(msg.quality().points_used()),
               static_cast<int>(msg.quality().ground_points())};
  return c;
}

std::pair<double, double> PoseDifference(const Pose3& a, const Pose3& b) {
  const double dp = (a.translation() - b.translation()).norm();
  const double dr = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  return {dp, dr};
}

Calibration MeanCalibration(const std::vector<Calibration>& pool) {
  Calibration mean = pool.back();
  for (size_t c = 0; c < mean.cameras.size(); ++c) {
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    Eigen::Vector4d q = Eigen::Vector4d::Zero();
    const Eigen::Quaterniond q0(pool.front().cameras[c].T_rig_cam.linear());
    for (const Calibration& p : pool) {
      t += p.cameras[c].T_rig_cam.translation();
      Eigen::Quaterniond qp(p.cameras[c].T_rig_cam.linear());
      if (qp.dot(q0) < 0) qp.coeffs() *= -1;
      q += qp.coeffs();
    }
    mean.cameras[c].T_rig_cam.translation() = t / static_cast<double>(pool.size());
    mean.cameras[c].T_rig_cam.linear() = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
  }
  // Planes z = a x + b y + c: the mean unit normal and the mean height along it.
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  double d = 0;
  for (const Calibration& p : pool) {
    const Eigen::Vector3d np = Eigen::Vector3d(-p.ground_plane.a, -p.ground_plane.b, 1).normalized();
    n += np;
    d += p.ground_plane.c * np.z();
  }
  n.normalize();
  d /= static_cast<double>(pool.size());
  mean.ground_plane = {-n.x() / n.z(), -n.y() / n.z(), d / n.z()};
  return mean;
}


}  // namespace asparagus::calib
