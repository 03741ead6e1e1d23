#include "calib_node/internal/matching.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "calib_node/internal/keypoints.h"

namespace asparagus::calib::internal {
namespace {

constexpr double kFineWindowPx = 20;  // windows below this are fine ones (fine_max_hamming applies)
constexpr int kNone = 1 << 30;

// Mutual best matches that pass Lowe's ratio both ways, keypoints of b competing only within the
// window around their prediction when there is one.
IndexPairs MutualBest(const cv::Mat& dist, const std::vector<Eigen::Vector2d>& nb,
                      const std::vector<std::optional<Eigen::Vector2d>>* predicted, double window,
                      int max_distance, double ratio) {
  const int rows = dist.rows, cols = dist.cols;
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
    row_ok[static_cast<size_t>(r)] = arg >= 0 && best < ratio * second;
  }
  IndexPairs out;
  for (int r = 0; r < rows; ++r) {
    const int c = best_in_row[static_cast<size_t>(r)];
    if (!row_ok[static_cast<size_t>(r)] || best_in_col[static_cast<size_t>(c)] != r) continue;
    if (!(col_best[static_cast<size_t>(c)] < ratio * col_second[static_cast<size_t>(c)])) continue;
    out.emplace_back(r, c);
  }
  return out;
}

// The candidates that an essential matrix (RANSAC) explains within epipolar_threshold_px.
IndexPairs VerifyEssential(const IndexPairs& candidates, const std::vector<Eigen::Vector2d>& na,
                           const std::vector<Eigen::Vector2d>& nb, double focal_px,
                           const config::CalibSolveOptions& options) {
  std::vector<cv::Point2d> pa, pb;
  for (const auto& [r, c] : candidates) {
    pa.emplace_back(na[static_cast<size_t>(r)].x(), na[static_cast<size_t>(r)].y());
    pb.emplace_back(nb[static_cast<size_t>(c)].x(), nb[static_cast<size_t>(c)].y());
  }
  cv::Mat mask;
  cv::setRNGSeed(1);  // replays must be bit-identical
  const cv::Mat E = cv::findEssentialMat(pa, pb, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.999,
                                         options.epipolar_threshold_px() / focal_px, mask);
  IndexPairs out;
  if (E.empty() || mask.empty()) return out;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (mask.at<uchar>(static_cast<int>(i))) out.push_back(candidates[i]);
  }
  return out;
}

// The median Sampson error, pixels, of matches between normalised points under T_a_b.
double MedianSampsonPx(const IndexPairs& matches, const std::vector<Eigen::Vector2d>& na,
                       const std::vector<Eigen::Vector2d>& nb, const Pose3& T_a_b, double focal_px) {
  // x_a^T E x_b = 0 with x_a = R x_b + t (T_a_b).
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
    errors.push_back(den > 0 ? focal_px * std::abs(num) / std::sqrt(den) : 0);
  }
  std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2), errors.end());
  return errors[errors.size() / 2];
}

}  // namespace

config::CalibSolveOptions CoarseOptions(const config::CalibSolveOptions& options) {
  config::CalibSolveOptions coarse = options;
  coarse.set_min_pair_matches(std::min(options.min_pair_matches(), options.coarse_min_pair_matches()));
  return coarse;
}

cv::Mat HammingDistances(const CameraFeatures& a, const CameraFeatures& b) {
  cv::Mat dist;
  cv::batchDistance(a.descriptors, b.descriptors, dist, CV_32S, cv::noArray(), cv::NORM_HAMMING);
  return dist;
}

std::optional<Eigen::Vector3d> GroundPoint(const Eigen::Vector2d& n, const Pose3& T_rig_cam) {
  const Eigen::Vector3d ray = T_rig_cam.linear() * n.homogeneous();
  const Eigen::Vector3d& o = T_rig_cam.translation();
  if (ray.z() >= -1e-6 || o.z() <= 0) return std::nullopt;
  return o + (-o.z() / ray.z()) * ray;
}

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

IndexPairs MatchNormalised(const cv::Mat& dist, const std::vector<Eigen::Vector2d>& na,
                           const std::vector<Eigen::Vector2d>& nb, double focal_px,
                           const std::vector<std::optional<Eigen::Vector2d>>* predicted, double window_px,
                           const config::CalibSolveOptions& options) {
  if (dist.rows < 2 || dist.cols < 2) return {};
  const int max_distance = predicted && window_px < kFineWindowPx ? static_cast<int>(options.fine_max_hamming()) : 256;
  const IndexPairs candidates =
      MutualBest(dist, nb, predicted, window_px / focal_px, max_distance, options.match_ratio());
  if (candidates.size() < std::max<size_t>(options.min_pair_matches(), 5)) return {};
  IndexPairs out = VerifyEssential(candidates, na, nb, focal_px, options);
  if (out.size() < options.min_pair_matches()) out.clear();
  return out;
}

IndexPairs MatchImages(const ImageView& a, const ImageView& b, bool same_instant, double focal_px,
                       double window_px, const config::CalibSolveOptions& options,
                       std::optional<Eigen::Vector2d>* ground_shift) {
  if (a.features->descriptors.rows < 2 || b.features->descriptors.rows < 2) return {};
  const cv::Mat dist = HammingDistances(*a.features, *b.features);
  std::optional<Eigen::Vector2d> shift = Eigen::Vector2d::Zero().eval();
  if (!same_instant) shift = GroundShift(*a.n, *b.n, dist, a.T_rig_cam, b.T_rig_cam);
  if (ground_shift) *ground_shift = shift;
  if (!shift) return MatchNormalised(dist, *a.n, *b.n, focal_px, nullptr, window_px, options);
  const auto predicted = PredictOnGround(*a.n, a.T_rig_cam, b.T_rig_cam, *shift);
  return MatchNormalised(dist, *a.n, *b.n, focal_px, &predicted, window_px, options);
}

std::vector<PairError> EpipolarErrors(const RigCameras& cameras, const std::vector<Pose3>& T_rig_cam,
                                      const InstantFeatures& instant, const config::CalibSolveOptions& options) {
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
      const Pose3& T_rig_a = T_rig_cam[static_cast<size_t>(a)];
      const Pose3& T_rig_b = T_rig_cam[static_cast<size_t>(b)];
      // The wide window (a knock moves the features by degrees): few matches, as in the coarse
      // pass of a solve, but a median of a dozen already tells a knock from noise.
      const auto matches = MatchImages({&fa, &na, T_rig_a}, {&fb, &nb, T_rig_b}, true, f,
                                       options.match_window_px(), coarse);
      if (matches.empty()) continue;
      out.push_back({a, b, static_cast<int>(matches.size()),
                     MedianSampsonPx(matches, na, nb, T_rig_a.inverse() * T_rig_b, f)});
    }
  }
  return out;
}

}  // namespace asparagus::calib::internal
