#include "calib_node/solver.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include "calib_node/ground_plane.h"

namespace asparagus::calib {
namespace {

// Where, in the full image, ORB found a keypoint. OpenCV's ORB scales the coordinates of a
// keypoint found on pyramid level l by 1.2^l, but the level images are resized (each from the
// previous, to round(size / 1.2^l), pixel centres aligned) so the true position differs: by
// -0.1 px at level 1 up to about +-0.7 px across the image at level 3 on a 1024 px width. The
// level shows in the keypoint's size (31 px patch times 1.2^l, common/features.cc); measured
// against sim truth (lab preset), this took the mean cross-camera residual from -0.14 px to
// 0.00 px, and the camera heights, all 0.8-2 mm low over six starts, to within 1.4 mm of both
// signs. A keypoint whose size is not of that form is taken as it is.
Eigen::Vector2d OrbPixel(const Keypoint& k, int width_px, int height_px) {
  const double level_f = std::log(k.size_px / 31.0) / std::log(1.2);
  const int level = static_cast<int>(std::lround(level_f));
  if (level <= 0 || level > 16 || std::abs(level_f - level) > 0.05 || width_px <= 0 || height_px <= 0) {
    return {k.x_px, k.y_px};
  }
  const float scale = std::pow(1.2f, static_cast<float>(level));  // ORB's float factor
  double x = k.x_px / scale, y = k.y_px / scale;
  auto level_size = [](int full, int l) { return l == 0 ? full : std::round(full / std::pow(1.2, l)); };
  for (int l = level; l >= 1; --l) {
    x = (x + 0.5) * (level_size(width_px, l - 1) / level_size(width_px, l)) - 0.5;
    y = (y + 0.5) * (level_size(height_px, l - 1) / level_size(height_px, l)) - 0.5;
  }
  return {x, y};
}

// Undistorted normalised coordinates (x/z, y/z) of every keypoint.
std::vector<Eigen::Vector2d> Normalise(const CameraFeatures& f, const CameraModel& m) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(f.keypoints.size());
  for (const Keypoint& k : f.keypoints) {
    const Eigen::Vector2d px = OrbPixel(k, f.image_width_px, f.image_height_px);
    out.push_back(m.Undistort({(px.x() - m.cx_px) / m.fx_px, (px.y() - m.cy_px) / m.fy_px}));
  }
  return out;
}

double FocalPx(const CameraModel& m) { return 0.5 * (m.fx_px + m.fy_px); }

constexpr int kMaxFineHamming = 100;

// Matching within the wide window finds a few dozen matches per pair on soil: pairs with fewer
// than min_pair_matches (down to 12) still count there.
config::CalibSolveOptions CoarseOptions(const config::CalibSolveOptions& options) {
  config::CalibSolveOptions coarse = options;
  coarse.set_min_pair_matches(std::min(options.min_pair_matches(), 12u));
  return coarse;
}

cv::Mat HammingDistances(const CameraFeatures& a, const CameraFeatures& b) {
  cv::Mat dist;
  cv::batchDistance(a.descriptors, b.descriptors, dist, CV_32S, cv::noArray(), cv::NORM_HAMMING);
  return dist;
}

// Where, in the ground plane of the rig frame (z = 0), the ray of normalised point n of a camera
// at T_rig_cam meets it; nullopt for rays at or above the horizon.
std::optional<Eigen::Vector3d> GroundPoint(const Eigen::Vector2d& n, const Pose3& T_rig_cam) {
  const Eigen::Vector3d ray = T_rig_cam.linear() * n.homogeneous();
  const Eigen::Vector3d& o = T_rig_cam.translation();
  if (ray.z() >= -1e-6 || o.z() <= 0) return std::nullopt;
  return o + (-o.z() / ray.z()) * ray;
}

// The normalised coordinates in image b of the ground points seen at na in image a, the ground
// having moved by shift_rig (rig frame) between the two images' instants; nullopt where the ray
// misses the ground or the point is behind b.
std::vector<std::optional<Eigen::Vector2d>> PredictOnGround(const std::vector<Eigen::Vector2d>& na,
                                                            const Pose3& T_rig_a, const Pose3& T_rig_b,
                                                            const Eigen::Vector2d& shift_rig) {
  std::vector<std::optional<Eigen::Vector2d>> out(na.size());
  const Pose3 T_b_rig = T_rig_b.inverse();
  for (size_t i = 0; i < na.size(); ++i) {
    const auto g = GroundPoint(na[i], T_rig_a);
    if (!g) continue;
    const Eigen::Vector3d p = T_b_rig * (*g + Eigen::Vector3d(shift_rig.x(), shift_rig.y(), 0));
    if (p.z() > 0) out[i] = p.head<2>() / p.z();
  }
  return out;
}

// The ground's displacement (rig frame) between two images of one camera at different instants:
// the mode, on a 1 cm grid, of the displacements of every keypoint's best descriptor match, both
// put on the ground by the prior pose. Weak soil texture makes most best matches wrong, but they
// scatter while the right ones agree. nullopt without a clear mode.
std::optional<Eigen::Vector2d> GroundShift(const std::vector<Eigen::Vector2d>& na,
                                           const std::vector<Eigen::Vector2d>& nb, const cv::Mat& dist,
                                           const Pose3& T_rig_a, const Pose3& T_rig_b) {
  constexpr double kBin = 0.01;
  std::vector<Eigen::Vector2d> shifts;
  std::map<std::pair<int, int>, int> votes;
  for (int r = 0; r < dist.rows; ++r) {
    const int* d = dist.ptr<int>(r);
    const int c = static_cast<int>(std::min_element(d, d + dist.cols) - d);
    const auto ga = GroundPoint(na[static_cast<size_t>(r)], T_rig_a);
    const auto gb = GroundPoint(nb[static_cast<size_t>(c)], T_rig_b);
    if (!ga || !gb) continue;
    const Eigen::Vector2d s = (*gb - *ga).head<2>();
    shifts.push_back(s);
    ++votes[{static_cast<int>(std::floor(s.x() / kBin)), static_cast<int>(std::floor(s.y() / kBin))}];
  }
  int best = 0;
  std::pair<int, int> peak{0, 0};
  for (const auto& [bin, count] : votes) {
    int sum = 0;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it = votes.find({bin.first + dx, bin.second + dy});
        if (it != votes.end()) sum += it->second;
      }
    }
    if (sum > best) {
      best = sum;
      peak = bin;
    }
  }
  // Random matches over a patch of about a square metre put ~shifts/10^4 votes in a 3 x 3 bin
  // window; ask for several times that and at least 8.
  if (best < std::max<int>(8, static_cast<int>(shifts.size() / 200))) return std::nullopt;
  const Eigen::Vector2d centre((peak.first + 0.5) * kBin, (peak.second + 0.5) * kBin);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (const Eigen::Vector2d& s : shifts) {
    if ((s - centre).norm() < 2 * kBin) {
      sum += s;
      ++n;
    }
  }
  return n > 0 ? std::optional<Eigen::Vector2d>(sum / n) : std::nullopt;
}

// Mutual best matches with Lowe's ratio, then essential-matrix RANSAC. With `predicted` (one
// entry per keypoint of a: its expected normalised position in b), only keypoints of b within
// window_px of the prediction compete: the ratio test then separates a match from its few
// neighbours instead of from the whole image of look-alike soil.
std::vector<std::pair<int, int>> MatchNormalised(const cv::Mat& dist,
                                                 const std::vector<Eigen::Vector2d>& na,
                                                 const std::vector<Eigen::Vector2d>& nb,
                                                 double focal_px,
                                                 const std::vector<std::optional<Eigen::Vector2d>>* predicted,
                                                 double window_px, const config::CalibSolveOptions& options) {
  std::vector<std::pair<int, int>> out;
  if (dist.rows < 2 || dist.cols < 2) return out;
  const double window = window_px / focal_px;
  // In a narrow window a keypoint often has one candidate, which passes the ratio test alone;
  // a cap on the distance then keeps unrelated texture out (random ORB pairs differ by ~128 bits).
  const int max_distance = predicted && window_px < 20 ? kMaxFineHamming : 256;
  const int rows = dist.rows, cols = dist.cols;
  constexpr int kNone = 1 << 30;
  std::vector<int> best_in_col(static_cast<size_t>(cols), -1);
  std::vector<int> col_best(static_cast<size_t>(cols), kNone), col_second(static_cast<size_t>(cols), kNone);
  std::vector<int> best_in_row(static_cast<size_t>(rows), -1);
  std::vector<bool> row_ok(static_cast<size_t>(rows), false);
  for (int r = 0; r < rows; ++r) {
    const int* d = dist.ptr<int>(r);
    const std::optional<Eigen::Vector2d>* q = predicted ? &(*predicted)[static_cast<size_t>(r)] : nullptr;
    if (q && !*q) continue;
    int best = kNone, second = kNone, arg = -1;
    for (int c = 0; c < cols; ++c) {
      if (q && (nb[static_cast<size_t>(c)] - **q).squaredNorm() > window * window) continue;
      if (d[c] > max_distance) continue;
      if (d[c] < best) {
        second = best;
        best = d[c];
        arg = c;
      } else if (d[c] < second) {
        second = d[c];
      }
      const size_t cu = static_cast<size_t>(c);
      if (d[c] < col_best[cu]) {
        col_second[cu] = col_best[cu];
        col_best[cu] = d[c];
        best_in_col[cu] = r;
      } else if (d[c] < col_second[cu]) {
        col_second[cu] = d[c];
      }
    }
    best_in_row[static_cast<size_t>(r)] = arg;
    // A lone candidate in the window passes the ratio test (second stays kNone).
    row_ok[static_cast<size_t>(r)] = arg >= 0 && best < options.match_ratio() * second;
  }
  std::vector<cv::Point2d> pa, pb;
  std::vector<std::pair<int, int>> candidates;
  for (int r = 0; r < rows; ++r) {
    const int c = best_in_row[static_cast<size_t>(r)];
    if (!row_ok[static_cast<size_t>(r)] || best_in_col[static_cast<size_t>(c)] != r) continue;
    if (!(col_best[static_cast<size_t>(c)] < options.match_ratio() * col_second[static_cast<size_t>(c)])) continue;
    candidates.emplace_back(r, c);
    const Eigen::Vector2d& x = na[static_cast<size_t>(r)];
    const Eigen::Vector2d& y = nb[static_cast<size_t>(c)];
    pa.emplace_back(x.x(), x.y());
    pb.emplace_back(y.x(), y.y());
  }
  if (candidates.size() < std::max<size_t>(options.min_pair_matches(), 5)) return out;
  cv::Mat mask;
  cv::setRNGSeed(1);  // replays must be bit-identical
  const cv::Mat E = cv::findEssentialMat(pa, pb, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.999,
                                         options.epipolar_threshold_px() / focal_px, mask);
  if (E.empty() || mask.empty()) return out;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (mask.at<uchar>(static_cast<int>(i))) out.push_back(candidates[i]);
  }
  if (out.size() < options.min_pair_matches()) out.clear();
  return out;
}

// Matches between two images under prior poses (the rig frame's ground at z = 0): guided by the
// ground when the images are of one instant, or of one camera at two instants (after estimating
// the ground's displacement); unguided otherwise.
std::vector<std::pair<int, int>> MatchImages(const CameraFeatures& a, const std::vector<Eigen::Vector2d>& na,
                                             const Pose3& T_rig_a, const CameraFeatures& b,
                                             const std::vector<Eigen::Vector2d>& nb, const Pose3& T_rig_b,
                                             bool same_instant, double focal_px, double window_px,
                                             const config::CalibSolveOptions& options,
                                             std::optional<Eigen::Vector2d>* ground_shift = nullptr) {
  if (a.descriptors.rows < 2 || b.descriptors.rows < 2) return {};
  const cv::Mat dist = HammingDistances(a, b);
  std::optional<Eigen::Vector2d> shift = Eigen::Vector2d::Zero().eval();
  if (!same_instant) shift = GroundShift(na, nb, dist, T_rig_a, T_rig_b);
  if (ground_shift) *ground_shift = shift;
  if (!shift) return MatchNormalised(dist, na, nb, focal_px, nullptr, window_px, options);
  const auto predicted = PredictOnGround(na, T_rig_a, T_rig_b, *shift);
  return MatchNormalised(dist, na, nb, focal_px, &predicted, window_px, options);
}

// Union-find over observation ids.
struct Disjoint {
  std::vector<int> parent;
  explicit Disjoint(int n) : parent(static_cast<size_t>(n)) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int x) {
    while (parent[static_cast<size_t>(x)] != x) {
      parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      x = parent[static_cast<size_t>(x)];
    }
    return x;
  }
  void Join(int a, int b) { parent[static_cast<size_t>(Find(a))] = Find(b); }
};

struct Observation {
  int instant = 0;  // index into the solve's instants
  int camera = 0;
  Eigen::Vector2d n;  // undistorted normalised coordinates
  bool kept = true;
};

struct Track {
  std::vector<Observation> obs;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  bool valid = false;
};

// 6-vector (angle-axis, translation) of T_a_b.
std::array<double, 6> ToParams(const Pose3& T) {
  const Eigen::AngleAxisd aa(T.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  return {r.x(), r.y(), r.z(), T.translation().x(), T.translation().y(), T.translation().z()};
}

Pose3 FromParams(const std::array<double, 6>& p) {
  const Eigen::Vector3d r(p[0], p[1], p[2]);
  Pose3 T = Pose3::Identity();
  if (r.norm() > 0) T.linear() = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  T.translation() << p[3], p[4], p[5];
  return T;
}

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& n, double focal_px) : n_(n), f_(focal_px) {}
  // rig: T_rig_world; cam: T_cam_rig; point: p_world.
  template <class T>
  bool operator()(const T* rig, const T* cam, const T* point, T* residual) const {
    T p_rig[3], p_cam[3];
    ceres::AngleAxisRotatePoint(rig, point, p_rig);
    for (int i = 0; i < 3; ++i) p_rig[i] += rig[3 + i];
    ceres::AngleAxisRotatePoint(cam, p_rig, p_cam);
    for (int i = 0; i < 3; ++i) p_cam[i] += cam[3 + i];
    residual[0] = f_ * (p_cam[0] / p_cam[2] - n_.x());
    residual[1] = f_ * (p_cam[1] / p_cam[2] - n_.y());
    return true;
  }
  Eigen::Vector2d n_;
  double f_;
};

// Keeps the distance between two optical centres at the measured baseline (the only metric
// information of a full solve).
struct BaselineCost {
  BaselineCost(double baseline_m, double weight) : baseline_m_(baseline_m), weight_(weight) {}
  template <class T>
  bool operator()(const T* cam_a, const T* cam_b, T* residual) const {
    // Centre c = -R^T t, R^T being the rotation by the negated angle-axis.
    T ra[3] = {-cam_a[0], -cam_a[1], -cam_a[2]}, rb[3] = {-cam_b[0], -cam_b[1], -cam_b[2]};
    T ta[3] = {-cam_a[3], -cam_a[4], -cam_a[5]}, tb[3] = {-cam_b[3], -cam_b[4], -cam_b[5]};
    T ca[3], cb[3];
    ceres::AngleAxisRotatePoint(ra, ta, ca);
    ceres::AngleAxisRotatePoint(rb, tb, cb);
    const T d = ceres::sqrt((ca[0] - cb[0]) * (ca[0] - cb[0]) + (ca[1] - cb[1]) * (ca[1] - cb[1]) +
                            (ca[2] - cb[2]) * (ca[2] - cb[2]));
    residual[0] = weight_ * (d - baseline_m_);
    return true;
  }
  double baseline_m_, weight_;
};

// Linear multi-view triangulation; nullopt when behind a camera or inconsistent beyond max_px.
std::optional<Eigen::Vector3d> Triangulate(const std::vector<Observation>& obs,
                                           const std::vector<Pose3>& T_cam_world,
                                           const std::vector<double>& focal, double max_px) {
  if (obs.size() < 2) return std::nullopt;
  Eigen::MatrixXd A(2 * obs.size(), 4);
  for (size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Matrix<double, 3, 4> P = T_cam_world[i].matrix().topRows<3>();
    A.row(static_cast<Eigen::Index>(2 * i)) = obs[i].n.x() * P.row(2) - P.row(0);
    A.row(static_cast<Eigen::Index>(2 * i + 1)) = obs[i].n.y() * P.row(2) - P.row(1);
  }
  const Eigen::Vector4d h = Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return std::nullopt;
  const Eigen::Vector3d p = h.head<3>() / h(3);
  // Enough parallax between the most distant rays (1 degree), else depth is unreliable.
  double max_angle = 0;
  std::vector<Eigen::Vector3d> rays;
  for (size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Vector3d p_cam = T_cam_world[i] * p;
    if (p_cam.z() <= 0) return std::nullopt;
    if ((p_cam.head<2>() / p_cam.z() - obs[i].n).norm() * focal[i] > max_px) return std::nullopt;
    rays.push_back(T_cam_world[i].linear().transpose() * obs[i].n.homogeneous().normalized());
  }
  for (size_t i = 0; i < rays.size(); ++i) {
    for (size_t j = i + 1; j < rays.size(); ++j) {
      max_angle = std::max(max_angle, std::acos(std::clamp(rays[i].dot(rays[j]), -1.0, 1.0)));
    }
  }
  if (max_angle < 1.0 * M_PI / 180) return std::nullopt;
  return p;
}

}  // namespace

int RigCameras::Index(const std::string& id) const {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::pair<int, int>> MatchPair(const CameraFeatures& a, const CameraModel& model_a,
                                           const CameraFeatures& b, const CameraModel& model_b,
                                           const config::CalibSolveOptions& options) {
  if (a.descriptors.rows < 2 || b.descriptors.rows < 2) return {};
  return MatchNormalised(HammingDistances(a, b), Normalise(a, model_a), Normalise(b, model_b),
                         0.5 * (FocalPx(model_a) + FocalPx(model_b)), nullptr, 0, options);
}

std::vector<PairError> EpipolarErrors(const RigCameras& cameras,
                                      const std::vector<Pose3>& T_rig_cam,
                                      const InstantFeatures& instant,
                                      const config::CalibSolveOptions& options) {
  std::vector<PairError> out;
  const config::CalibSolveOptions coarse = CoarseOptions(options);
  for (size_t i = 0; i < instant.cameras.size(); ++i) {
    for (size_t j = i + 1; j < instant.cameras.size(); ++j) {
      const CameraFeatures& fa = instant.cameras[i];
      const CameraFeatures& fb = instant.cameras[j];
      const int a = cameras.Index(fa.camera_id), b = cameras.Index(fb.camera_id);
      if (a < 0 || b < 0) continue;
      const CameraModel& ma = cameras.models[static_cast<size_t>(a)];
      const CameraModel& mb = cameras.models[static_cast<size_t>(b)];
      const auto na = Normalise(fa, ma), nb = Normalise(fb, mb);
      const double f = 0.5 * (FocalPx(ma) + FocalPx(mb));
      // The wide window (a knock moves the features by degrees): few matches, as in the coarse
      // pass of a solve, but a median of a dozen already tells a knock from noise.
      const auto matches = MatchImages(fa, na, T_rig_cam[static_cast<size_t>(a)], fb, nb,
                                       T_rig_cam[static_cast<size_t>(b)], true, f,
                                       options.match_window_px(), coarse);
      if (matches.empty()) continue;
      // x_a^T E x_b = 0 with x_a = R x_b + t (T_a_b).
      const Pose3 T_a_b = T_rig_cam[static_cast<size_t>(a)].inverse() * T_rig_cam[static_cast<size_t>(b)];
      const Eigen::Vector3d t = T_a_b.translation();
      Eigen::Matrix3d tx;
      tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
      const Eigen::Matrix3d E = tx * T_a_b.linear();
      std::vector<double> errors;
      for (const auto& [ia, ib] : matches) {
        const Eigen::Vector3d xa = na[static_cast<size_t>(ia)].homogeneous();
        const Eigen::Vector3d xb = nb[static_cast<size_t>(ib)].homogeneous();
        const Eigen::Vector3d Exb = E * xb, Etxa = E.transpose() * xa;
        const double num = xa.dot(Exb);
        const double den = Exb.head<2>().squaredNorm() + Etxa.head<2>().squaredNorm();
        errors.push_back(den > 0 ? f * std::abs(num) / std::sqrt(den) : 0);
      }
      std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2), errors.end());
      out.push_back({a, b, static_cast<int>(matches.size()), errors[errors.size() / 2]});
    }
  }
  return out;
}

namespace {

// One pass of matching (guided by the problem's prior within window_px), structure from motion
// and bundle adjustment. `min_tracks`: fewer feature tracks fail the pass.
Result<Solution> SolveOnce(const SolveProblem& problem, const std::vector<InstantFeatures>& instants,
                           const config::CalibSolveOptions& options, double window_px, size_t min_tracks,
                           const std::vector<std::optional<Pose3>>* initial_T_rig_world = nullptr) {
  using R = Result<Solution>;
  const RigCameras& cams = problem.cameras;
  const int num_cameras = static_cast<int>(cams.ids.size());
  const int num_instants = static_cast<int>(instants.size());
  if (num_instants == 0) return R::Failure("no instants to solve");
  std::vector<double> focal;
  for (const CameraModel& m : cams.models) focal.push_back(FocalPx(m));

  // Features per (instant, camera), normalised; observation ids for the tracks.
  struct Image {
    const CameraFeatures* features = nullptr;
    std::vector<Eigen::Vector2d> n;
    int first_id = 0;
  };
  std::vector<std::vector<Image>> images(static_cast<size_t>(num_instants),
                                         std::vector<Image>(static_cast<size_t>(num_cameras)));
  int num_ids = 0;
  for (int t = 0; t < num_instants; ++t) {
    for (const CameraFeatures& f : instants[static_cast<size_t>(t)].cameras) {
      const int c = cams.Index(f.camera_id);
      if (c < 0) continue;
      Image& im = images[static_cast<size_t>(t)][static_cast<size_t>(c)];
      im.features = &f;
      im.n = Normalise(f, cams.models[static_cast<size_t>(c)]);
      im.first_id = num_ids;
      num_ids += static_cast<int>(f.keypoints.size());
    }
  }

  // Matches across cameras at one instant, and of each camera over successive instants.
  Disjoint sets(num_ids);
  std::vector<int> pair_matches(static_cast<size_t>(num_cameras * num_cameras), 0);
  // Ground displacement from instant t to t + 1 seen by each camera, for posing instants that PnP
  // cannot pose.
  std::vector<std::vector<Eigen::Vector2d>> shifts(static_cast<size_t>(num_instants));
  auto match = [&](int t1, int c1, int t2, int c2) {
    const Image& a = images[static_cast<size_t>(t1)][static_cast<size_t>(c1)];
    const Image& b = images[static_cast<size_t>(t2)][static_cast<size_t>(c2)];
    if (!a.features || !b.features) return;
    std::optional<Eigen::Vector2d> shift;
    const auto m = MatchImages(*a.features, a.n, problem.prior_T_rig_cam[static_cast<size_t>(c1)],
                               *b.features, b.n, problem.prior_T_rig_cam[static_cast<size_t>(c2)],
                               t1 == t2, 0.5 * (focal[static_cast<size_t>(c1)] + focal[static_cast<size_t>(c2)]),
                               window_px, options, &shift);
    if (t1 != t2 && shift && m.size() >= options.min_pair_matches()) shifts[static_cast<size_t>(t1)].push_back(*shift);
    for (const auto& [i, j] : m) sets.Join(a.first_id + i, b.first_id + j);
    if (t1 == t2) pair_matches[static_cast<size_t>(c1 * num_cameras + c2)] += static_cast<int>(m.size());
  };
  for (int t = 0; t < num_instants; ++t) {
    for (int c1 = 0; c1 < num_cameras; ++c1) {
      for (int c2 = c1 + 1; c2 < num_cameras; ++c2) match(t, c1, t, c2);
      if (t + 1 < num_instants) match(t, c1, t + 1, c1);
    }
  }

  // Tracks: connected observations, dropping those that hold two keypoints of one image.
  std::vector<Track> tracks;
  {
    std::map<int, std::vector<Observation>> by_root;
    std::map<int, bool> conflict;
    std::map<int, std::vector<int>> seen_images;
    for (int t = 0; t < num_instants; ++t) {
      for (int c = 0; c < num_cameras; ++c) {
        const Image& im = images[static_cast<size_t>(t)][static_cast<size_t>(c)];
        for (size_t k = 0; k < im.n.size(); ++k) {
          const int id = im.first_id + static_cast<int>(k);
          const int root = sets.Find(id);
          auto& images_seen = seen_images[root];
          const int image_key = t * num_cameras + c;
          if (std::find(images_seen.begin(), images_seen.end(), image_key) != images_seen.end()) {
            conflict[root] = true;
          }
          images_seen.push_back(image_key);
          by_root[root].push_back({t, c, im.n[k], true});
        }
      }
    }
    for (auto& [root, obs] : by_root) {
      if (obs.size() < 2 || conflict.count(root)) continue;
      Track track;
      track.obs = std::move(obs);
      tracks.push_back(std::move(track));
    }
  }
  if (tracks.size() < min_tracks) {
    return R::Failure("only " + std::to_string(tracks.size()) + " feature tracks from " +
                      std::to_string(num_instants) + " instants (need " +
                      std::to_string(min_tracks) + ")");
  }

  // Starting poses: cameras from the prior, the first instant with features defines the world,
  // later ones by PnP on the points triangulated so far.
  std::vector<Pose3> T_cam_rig(static_cast<size_t>(num_cameras));
  for (int c = 0; c < num_cameras; ++c) {
    T_cam_rig[static_cast<size_t>(c)] = problem.prior_T_rig_cam[static_cast<size_t>(c)].inverse();
  }
  std::vector<std::optional<Pose3>> T_rig_world(static_cast<size_t>(num_instants));
  const double init_max_px = 60;  // the prior may be a degree or more off
  auto triangulate_all = [&] {
    for (Track& track : tracks) {
      std::vector<Observation> obs;
      std::vector<Pose3> poses;
      std::vector<double> f;
      for (const Observation& o : track.obs) {
        if (!o.kept || !T_rig_world[static_cast<size_t>(o.instant)]) continue;
        obs.push_back(o);
        poses.push_back(T_cam_rig[static_cast<size_t>(o.camera)] * *T_rig_world[static_cast<size_t>(o.instant)]);
        f.push_back(focal[static_cast<size_t>(o.camera)]);
      }
      const auto p = Triangulate(obs, poses, f, init_max_px);
      track.valid = p.has_value();
      if (p) track.p_world = *p;
    }
  };
  int first = -1;
  for (int t = 0; t < num_instants && first < 0; ++t) {
    for (int c = 0; c < num_cameras; ++c) {
      if (images[static_cast<size_t>(t)][static_cast<size_t>(c)].features) first = t;
    }
  }
  if (first < 0) return R::Failure("no camera sent features");
  T_rig_world[static_cast<size_t>(first)] = Pose3::Identity();
  if (initial_T_rig_world && (*initial_T_rig_world)[static_cast<size_t>(first)]) {
    for (int t = first; t < num_instants; ++t) T_rig_world[static_cast<size_t>(t)] = (*initial_T_rig_world)[static_cast<size_t>(t)];
  }
  triangulate_all();
  for (int t = first + 1; t < num_instants; ++t) {
    if (T_rig_world[static_cast<size_t>(t)]) continue;  // from the coarse pass
    int best_inliers = 0;
    for (int c = 0; c < num_cameras; ++c) {
      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> image;
      for (const Track& track : tracks) {
        if (!track.valid) continue;
        for (const Observation& o : track.obs) {
          if (o.instant == t && o.camera == c) {
            object.emplace_back(track.p_world.x(), track.p_world.y(), track.p_world.z());
            image.emplace_back(o.n.x(), o.n.y());
          }
        }
      }
      if (object.size() < 12) continue;
      cv::Mat rvec, tvec;
      std::vector<int> inliers;
      cv::setRNGSeed(1);
      if (!cv::solvePnPRansac(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec,
                              false, 200, 10.0 / focal[static_cast<size_t>(c)], 0.999, inliers,
                              cv::SOLVEPNP_EPNP)) {
        continue;
      }
      if (static_cast<int>(inliers.size()) <= best_inliers) continue;
      best_inliers = static_cast<int>(inliers.size());
      const std::array<double, 6> p = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                                       tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
      T_rig_world[static_cast<size_t>(t)] = T_cam_rig[static_cast<size_t>(c)].inverse() * FromParams(p);
    }
    if (best_inliers < 12 && T_rig_world[static_cast<size_t>(t - 1)] && !shifts[static_cast<size_t>(t - 1)].empty()) {
      // The ground moved by the cameras' median shift (the rig's yaw change is negligible
      // between instants); the bundle adjustment refines it.
      auto& s = shifts[static_cast<size_t>(t - 1)];
      std::sort(s.begin(), s.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x(); });
      Pose3 T_next_prev = Pose3::Identity();
      T_next_prev.translation().head<2>() = s[s.size() / 2];
      T_rig_world[static_cast<size_t>(t)] = T_next_prev * *T_rig_world[static_cast<size_t>(t - 1)];
      best_inliers = 12;
    }
    if (best_inliers >= 12) triangulate_all();
  }

  // Bundle adjustment, twice: the second round without the outliers of the first.
  std::vector<std::array<double, 6>> cam_params(static_cast<size_t>(num_cameras));
  for (int c = 0; c < num_cameras; ++c) cam_params[static_cast<size_t>(c)] = ToParams(T_cam_rig[static_cast<size_t>(c)]);
  std::vector<std::array<double, 6>> rig_params(static_cast<size_t>(num_instants));
  for (int t = 0; t < num_instants; ++t) {
    if (T_rig_world[static_cast<size_t>(t)]) rig_params[static_cast<size_t>(t)] = ToParams(*T_rig_world[static_cast<size_t>(t)]);
  }
  const bool full = std::none_of(problem.held.begin(), problem.held.end(), [](bool h) { return h; });
  std::string solver_report;
  for (int round = 0; round < 3; ++round) {
    ceres::Problem ba;
    int residuals = 0;
    for (Track& track : tracks) {
      if (!track.valid) continue;
      for (const Observation& o : track.obs) {
        if (!o.kept || !T_rig_world[static_cast<size_t>(o.instant)]) continue;
        auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 6, 3>(
            new ReprojectionCost(o.n, focal[static_cast<size_t>(o.camera)]));
        ba.AddResidualBlock(cost, round == 0 ? static_cast<ceres::LossFunction*>(new ceres::CauchyLoss(2.0))
                                       : new ceres::HuberLoss(1.0),
                            rig_params[static_cast<size_t>(o.instant)].data(),
                            cam_params[static_cast<size_t>(o.camera)].data(), track.p_world.data());
        ++residuals;
      }
    }
    if (residuals == 0) return R::Failure("no triangulated points to adjust");
    // The world is the first instant's rig (or, when none of its points survived, the first
    // instant that has some): held, or the problem has a free gauge. Ceres aborts on a block
    // that is not in the problem.
    for (int t = first; t < num_instants; ++t) {
      double* block = rig_params[static_cast<size_t>(t)].data();
      if (T_rig_world[static_cast<size_t>(t)] && ba.HasParameterBlock(block)) {
        ba.SetParameterBlockConstant(block);
        break;
      }
    }
    for (int c = 0; c < num_cameras; ++c) {
      double* block = cam_params[static_cast<size_t>(c)].data();
      if (!ba.HasParameterBlock(block)) continue;
      const bool held = full ? c == 0 : problem.held[static_cast<size_t>(c)];
      if (held) ba.SetParameterBlockConstant(block);
    }
    if (full) {
      double* a = cam_params[static_cast<size_t>(problem.scale_a)].data();
      double* b = cam_params[static_cast<size_t>(problem.scale_b)].data();
      if (!ba.HasParameterBlock(a) || !ba.HasParameterBlock(b)) {
        return R::Failure("scale cameras " + cams.ids[static_cast<size_t>(problem.scale_a)] + ", " +
                          cams.ids[static_cast<size_t>(problem.scale_b)] + " are not both in the solve");
      }
      // 1e4 per metre: a 0.1 mm baseline error costs as much as a pixel.
      ba.AddResidualBlock(new ceres::AutoDiffCostFunction<BaselineCost, 1, 6, 6>(
                              new BaselineCost(problem.baseline_m, 1e4)),
                          nullptr, a, b);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.max_num_iterations = static_cast<int>(options.max_solver_iterations());
    so.num_threads = 1;
    so.function_tolerance = 1e-9;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &ba, &summary);
    solver_report = summary.BriefReport();
    if (!summary.IsSolutionUsable()) return R::Failure("bundle adjustment failed: " + solver_report);

    // Outliers: observations beyond the threshold; tracks left with fewer than 2 observations.
    for (Track& track : tracks) {
      if (!track.valid) continue;
      int kept = 0;
      for (Observation& o : track.obs) {
        if (!o.kept || !T_rig_world[static_cast<size_t>(o.instant)]) continue;
        const Pose3 T_cam_world = FromParams(cam_params[static_cast<size_t>(o.camera)]) *
                                  FromParams(rig_params[static_cast<size_t>(o.instant)]);
        const Eigen::Vector3d p = T_cam_world * track.p_world;
        const double err = p.z() <= 0 ? 1e9 : (p.head<2>() / p.z() - o.n).norm() * focal[static_cast<size_t>(o.camera)];
        const double limit = round == 0 ? 4 * options.outlier_threshold_px() : options.outlier_threshold_px();
        if (err > limit) o.kept = false;
        if (o.kept) ++kept;
      }
      if (kept < 2) track.valid = false;
    }
  }

  // Quality over the kept observations.
  Solution solution;
  std::vector<double> sum_sq(static_cast<size_t>(num_cameras), 0);
  std::vector<int> count(static_cast<size_t>(num_cameras), 0);
  std::vector<Eigen::Vector3d> points;
  std::vector<const Track*> point_tracks;
  for (const Track& track : tracks) {
    if (!track.valid) continue;
    points.push_back(track.p_world);
    point_tracks.push_back(&track);
    for (const Observation& o : track.obs) {
      if (!o.kept || !T_rig_world[static_cast<size_t>(o.instant)]) continue;
      const Pose3 T_cam_world = FromParams(cam_params[static_cast<size_t>(o.camera)]) *
                                FromParams(rig_params[static_cast<size_t>(o.instant)]);
      const Eigen::Vector3d p = T_cam_world * track.p_world;
      const double e2 = ((p.head<2>() / p.z() - o.n) * focal[static_cast<size_t>(o.camera)]).squaredNorm();
      sum_sq[static_cast<size_t>(o.camera)] += e2;
      ++count[static_cast<size_t>(o.camera)];
    }
  }
  double total_sq = 0;
  int total = 0;
  for (int c = 0; c < num_cameras; ++c) {
    total_sq += sum_sq[static_cast<size_t>(c)];
    total += count[static_cast<size_t>(c)];
  }
  solution.quality.points_used = static_cast<int>(points.size());
  solution.quality.reprojection_rms_px = total ? std::sqrt(total_sq / total) : 0;

  // The ground as the rig saw it at each instant: RANSAC and least squares over the points
  // observed then, in that instant's rig frame; the output ground is their mean. One plane
  // through all the points in the world would suffer from the reconstruction's drift along the
  // travel (temporal matches are its weakest links: over 16 instants on the farm preset only
  // 59 % of the points fitted one 3 mm band), and a rotation error of one instant's pose would
  // tilt the mean. Instants with too few points are left out (their pose rests on little).
  constexpr size_t kMinInstantGroundPoints = 20;
  std::vector<std::vector<int>> instant_points(static_cast<size_t>(num_instants));
  for (size_t i = 0; i < point_tracks.size(); ++i) {
    std::vector<bool> seen(static_cast<size_t>(num_instants), false);
    for (const Observation& o : point_tracks[i]->obs) {
      if (o.kept) seen[static_cast<size_t>(o.instant)] = true;
    }
    for (int t = 0; t < num_instants; ++t) {
      if (seen[static_cast<size_t>(t)]) instant_points[static_cast<size_t>(t)].push_back(static_cast<int>(i));
    }
  }
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  double d_sum = 0;
  std::vector<bool> on_ground(points.size(), false);
  double residual_sq = 0;
  int residual_count = 0;
  size_t most_seen = 0;
  std::string ground_failure;
  for (int t = 0; t < num_instants; ++t) {
    const std::vector<int>& seen = instant_points[static_cast<size_t>(t)];
    if (!T_rig_world[static_cast<size_t>(t)]) continue;
    most_seen = std::max(most_seen, seen.size());
    if (seen.size() < kMinInstantGroundPoints) continue;
    const Pose3 T = FromParams(rig_params[static_cast<size_t>(t)]);
    std::vector<Eigen::Vector3d> p_rig;
    for (int i : seen) p_rig.push_back(T * points[static_cast<size_t>(i)]);
    const auto fit = FitGroundPlane(p_rig, options.ground_inlier_mm() * 1e-3,
                                    static_cast<int>(options.ground_ransac_iterations()));
    if (!fit.ok()) {
      ground_failure = fit.reason();
      continue;
    }
    if (fit.value().inliers.size() < kMinInstantGroundPoints) {
      ground_failure = "ground plane: at most " + std::to_string(fit.value().inliers.size()) + " of " +
                       std::to_string(seen.size()) + " points of one instant on a plane (need " +
                       std::to_string(kMinInstantGroundPoints) + ")";
      continue;
    }
    const GroundPlane& g = fit.value().plane;
    for (int k : fit.value().inliers) {
      on_ground[static_cast<size_t>(seen[static_cast<size_t>(k)])] = true;
      residual_sq += std::pow(PlaneDistance(g, p_rig[static_cast<size_t>(k)]), 2);
      ++residual_count;
    }
    const Eigen::Vector3d n = Eigen::Vector3d(-g.a, -g.b, 1).normalized();
    n_sum += n;
    d_sum += -g.c * n.z();  // n . p + d = 0
    solution.posed_instants.push_back(t);
  }
  if (solution.posed_instants.empty()) {
    if (ground_failure.empty()) {
      ground_failure = "ground plane: only " + std::to_string(most_seen) +
                       " triangulated points at the best-seen instant (need " +
                       std::to_string(kMinInstantGroundPoints) + ")";
    }
    return R::Failure(ground_failure);
  }
  solution.quality.ground_points = static_cast<int>(std::count(on_ground.begin(), on_ground.end(), true));
  solution.quality.plane_residual_mm = std::sqrt(residual_sq / residual_count) * 1e3;
  const Eigen::Vector3d n_rig = n_sum.normalized();
  const double d_rig = d_sum / n_sum.norm();  // the mean plane, rescaled to a unit normal
  const GroundPlane plane_rig{-n_rig.x() / n_rig.z(), -n_rig.y() / n_rig.z(), -d_rig / n_rig.z()};

  // The output rig frame. Its x is the travel between the first and last posed instants, as
  // seen from the rig on average over the posed instants (like the ground): seen from the first
  // instant alone, its rotation error (0.08 deg of yaw measured on the lab preset) became the
  // frame's.
  std::vector<Pose3> T_s_cam(static_cast<size_t>(num_cameras));
  for (int c = 0; c < num_cameras; ++c) T_s_cam[static_cast<size_t>(c)] = FromParams(cam_params[static_cast<size_t>(c)]).inverse();
  const Pose3 T_world_first = FromParams(rig_params[static_cast<size_t>(solution.posed_instants.front())]).inverse();
  const Pose3 T_world_last = FromParams(rig_params[static_cast<size_t>(solution.posed_instants.back())]).inverse();
  const Eigen::Vector3d travel_world = T_world_last.translation() - T_world_first.translation();
  solution.travel_m = travel_world.norm();
  Eigen::Vector3d travel_s = Eigen::Vector3d::Zero();
  for (int t : solution.posed_instants) travel_s += FromParams(rig_params[static_cast<size_t>(t)]).linear() * travel_world;
  travel_s /= static_cast<double>(solution.posed_instants.size());
  Pose3 T_out_s = Pose3::Identity();
  if (full) {
    const Pose3 T_g_s = GroundAlignment(plane_rig.a, plane_rig.b, plane_rig.c);
    Pose3 T_yaw = Pose3::Identity();
    const Eigen::Vector3d travel_g = T_g_s.linear() * travel_s;
    if (travel_g.head<2>().norm() >= options.min_heading_travel_m()) {
      T_yaw.linear() = Eigen::AngleAxisd(-std::atan2(travel_g.y(), travel_g.x()), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    T_out_s = T_yaw * T_g_s;
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (const Pose3& T : T_s_cam) centroid += (T_out_s * T).translation().head<2>();
    centroid /= num_cameras;
    Pose3 T_shift = Pose3::Identity();
    T_shift.translation().head<2>() = problem.centroid_xy_m - centroid;
    T_out_s = T_shift * T_out_s;
  }
  for (int c = 0; c < num_cameras; ++c) {
    CameraPose pose;
    pose.camera_id = cams.ids[static_cast<size_t>(c)];
    pose.T_rig_cam = T_out_s * T_s_cam[static_cast<size_t>(c)];
    pose.observations = count[static_cast<size_t>(c)];
    pose.reprojection_rms_px = count[static_cast<size_t>(c)] ? std::sqrt(sum_sq[static_cast<size_t>(c)] / count[static_cast<size_t>(c)]) : 0;
    solution.cameras.push_back(pose);
  }
  const Eigen::Vector3d n_out = T_out_s.linear() * n_rig;
  const double d_out = d_rig - n_out.dot(T_out_s.translation());
  solution.ground_plane = {-n_out.x() / n_out.z(), -n_out.y() / n_out.z(), -d_out / n_out.z()};
  for (int t : solution.posed_instants) {
    solution.T_rig_world.push_back(T_out_s * FromParams(rig_params[static_cast<size_t>(t)]));
  }
  return solution;
}

}  // namespace

Result<Solution> Solve(const SolveProblem& problem, const std::vector<InstantFeatures>& instants,
                       const config::CalibSolveOptions& options) {
  // Coarse to fine: matches guided by the prior within match_window_px (wide enough for its
  // error, so crowded with look-alike soil) give a first solution; matched again within a few
  // pixels of where that solution puts them, most repeatable keypoints find their partner.
  const size_t coarse_tracks = std::max<size_t>(20, options.min_points() / 10);
  // Its matches are few, so pairs with fewer than min_pair_matches still count.
  const config::CalibSolveOptions coarse_options = CoarseOptions(options);
  const Result<Solution> coarse =
      SolveOnce(problem, instants, coarse_options, options.match_window_px(), coarse_tracks);
  if (!coarse.ok()) return coarse;
  SolveProblem fine = problem;
  for (size_t c = 0; c < problem.cameras.ids.size(); ++c) {
    if (!problem.held.empty() && problem.held[c]) continue;
    fine.prior_T_rig_cam[c] = coarse.value().cameras[c].T_rig_cam;
  }
  // The coarse pass's rig poses start the fine one: posed afresh by PnP, an instant whose
  // temporal links are weak could settle apart from the others (measured: 3 of 8 instants lost
  // their ground on one lab start).
  std::vector<std::optional<Pose3>> initial(instants.size());
  for (size_t k = 0; k < coarse.value().posed_instants.size(); ++k) {
    initial[static_cast<size_t>(coarse.value().posed_instants[k])] = coarse.value().T_rig_world[k];
  }
  return SolveOnce(fine, instants, options, options.fine_match_window_px(), options.min_points(), &initial);
}

}  // namespace asparagus::calib
