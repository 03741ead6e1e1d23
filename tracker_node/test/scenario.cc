#include "tracker_node/test/scenario.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace asparagus::tracker::testing {

std::vector<SpearTruth> RandomRow(uint64_t seed, int count, double x_start_m, double min_gap_m, double max_gap_m,
                                  double y_half_m, double min_height_m, double max_height_m) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> gap(min_gap_m, max_gap_m), y(-y_half_m, y_half_m),
      h(min_height_m, max_height_m);
  std::vector<SpearTruth> spears;
  double x = x_start_m;
  for (int i = 0; i < count; ++i) {
    SpearTruth s;
    s.id = i + 1;
    s.base_field = Eigen::Vector2d(x, y(rng));
    s.height_m = h(rng);
    spears.push_back(s);
    x += gap(rng);
  }
  return spears;
}

cv::Mat SoilTexture(uint64_t seed, int width_px, int height_px) {
  // Clods and grains at several scales, as soil has: fine grain for LK's precision, coarse
  // structure for its upper pyramid levels.
  cv::RNG rng(seed);
  cv::Mat sum = cv::Mat::zeros(height_px, width_px, CV_32F);
  for (const auto& [sigma, weight] : {std::pair{1.5, 1.0}, std::pair{5.0, 1.0}, std::pair{16.0, 1.2}}) {
    cv::Mat noise(height_px, width_px, CV_32F), smooth;
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::GaussianBlur(noise, smooth, cv::Size(0, 0), sigma);
    cv::Scalar mean, stddev;
    cv::meanStdDev(smooth, mean, stddev);
    sum += (smooth - mean[0]) * (weight / stddev[0]);
  }
  cv::Mat out;
  cv::normalize(sum, sum, 20, 180, cv::NORM_MINMAX);
  sum.convertTo(out, CV_8U);
  return out;
}

Scenario::Scenario(const ScenarioOptions& options, std::vector<SpearTruth> spears)
    : options_(options), spears_(std::move(spears)) {
  // Integrate the speed profile finely, so that a change of speed is exact enough.
  const double dt = 1.0 / options_.frame_rate_hz;
  x_at_frame_.resize(options_.frames);
  double x = options_.start_x_m;
  for (int k = 0; k < options_.frames; ++k) {
    x_at_frame_[k] = x;
    constexpr int kSub = 20;
    for (int s = 0; s < kSub; ++s) x += Speed((k + (s + 0.5) / kSub) * dt) * dt / kSub;
  }
  if (options_.ground_images) {
    const double margin = 0.7;
    texture_origin_m_ = Eigen::Vector2d(options_.start_x_m + options_.view_x_min_m - margin,
                                        options_.view_y_min_m - margin);
    const double x_end = x + options_.view_x_max_m + margin;
    const int w = static_cast<int>(std::ceil((x_end - texture_origin_m_.x()) / 0.001));
    const int h = static_cast<int>(std::ceil((options_.view_y_max_m + margin - texture_origin_m_.y()) / 0.001));
    texture_ = SoilTexture(options_.seed * 7919 + 17, w, h);
  }
}

double Scenario::Speed(double t) const {
  if (options_.speed_after_m_s < 0 || t <= options_.speed_change_at_s) return options_.speed_m_s;
  const double f = std::min(1.0, (t - options_.speed_change_at_s) / options_.speed_ramp_s);
  return options_.speed_m_s + f * (options_.speed_after_m_s - options_.speed_m_s);
}

Pose3 Scenario::TruePose(int index) const {
  const double t = index / options_.frame_rate_hz;
  Pose3 pose = Pose3::Identity();
  pose.translation() = Eigen::Vector3d(x_at_frame_.at(index), options_.sway_m * std::sin(2 * M_PI * options_.sway_hz * t), 0);
  return pose;
}

bool Scenario::Dropped(int index) const {
  return std::find(options_.dropped_frames.begin(), options_.dropped_frames.end(), index) !=
         options_.dropped_frames.end();
}

GroundGrid Scenario::Grid() const {
  GroundGrid g;
  g.origin_x_m = options_.view_x_min_m;
  g.origin_y_m = options_.view_y_min_m;
  g.resolution_m_per_px = 0.001;
  g.width_px = static_cast<int>(std::lround((options_.view_x_max_m - options_.view_x_min_m) / 0.001));
  g.height_px = static_cast<int>(std::lround((options_.view_y_max_m - options_.view_y_min_m) / 0.001));
  return g;
}

cv::Mat Scenario::RenderGround(const Pose3& T_field_rig, const std::vector<Eigen::Vector2d>& spears_rig,
                               const std::vector<double>& heights) const {
  const GroundGrid grid = Grid();
  // Ground-image pixel -> texture pixel: tex = R px + (R origin + t - tex_origin) / res.
  const Eigen::Matrix2d R = T_field_rig.linear().topLeftCorner<2, 2>();
  const Eigen::Vector2d origin(grid.origin_x_m, grid.origin_y_m);
  const Eigen::Vector2d offset = (R * origin + T_field_rig.translation().head<2>() - texture_origin_m_) / 0.001;
  cv::Mat M = (cv::Mat_<double>(2, 3) << R(0, 0), R(0, 1), offset.x(), R(1, 0), R(1, 1), offset.y());
  cv::Mat image;
  cv::warpAffine(texture_, image, M, cv::Size(grid.width_px, grid.height_px), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REFLECT_101);
  // Chicken feet: one arm per camera, pointing away from it (cameras at azimuths -30, -90,
  // -150 deg), as long as the spear's shadow on the ground from 0.6 m.
  for (size_t i = 0; i < spears_rig.size(); ++i) {
    const Eigen::Vector2d px = (spears_rig[i] - origin) / 0.001;
    const double length_px = heights[i] * 0.45 / std::max(0.05, 0.6 - heights[i]) / 0.001;
    for (double az_deg : {150.0, 90.0, 30.0}) {
      const double a = az_deg * M_PI / 180;
      const cv::Point p0(static_cast<int>(px.x()), static_cast<int>(px.y()));
      const cv::Point p1(static_cast<int>(px.x() + length_px * std::cos(a)), static_cast<int>(px.y() + length_px * std::sin(a)));
      cv::line(image, p0, p1, cv::Scalar(240), 7, cv::LINE_8);
    }
  }
  return image;
}

ScenarioFrame Scenario::Frame(int index) const {
  ScenarioFrame f;
  f.index = index;
  f.T_field_rig = TruePose(index);
  const double dt = 1.0 / options_.frame_rate_hz;
  f.input.stamp = 1'000'000'000 + static_cast<TimeNs>(std::llround(index * 1e9 / options_.frame_rate_hz));
  std::mt19937_64 rng(options_.seed * 1'000'003 + static_cast<uint64_t>(index));
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);

  const Pose3 T_rig_field = f.T_field_rig.inverse();
  std::vector<Eigen::Vector2d> visible_rig;
  std::vector<double> visible_heights;
  for (const SpearTruth& s : spears_) {
    const Eigen::Vector3d p = T_rig_field * Eigen::Vector3d(s.base_field.x(), s.base_field.y(), 0);
    if (p.x() < options_.view_x_min_m || p.x() > options_.view_x_max_m || p.y() < options_.view_y_min_m ||
        p.y() > options_.view_y_max_m) {
      continue;
    }
    visible_rig.push_back(p.head<2>());
    visible_heights.push_back(s.height_m);
    auto hidden = options_.hidden.find(s.id);
    if (hidden != options_.hidden.end() && index >= hidden->second.first &&
        index < hidden->second.first + hidden->second.second) {
      continue;
    }
    if (u01(rng) > options_.detection_probability) continue;
    Hypothesis h;
    h.base_rig = p.head<2>() + options_.base_sigma_m * Eigen::Vector2d(n01(rng), n01(rng));
    h.base_covariance_m2 = Eigen::Matrix2d::Identity() * options_.base_sigma_m * options_.base_sigma_m;
    h.stem_length_m = s.height_m + options_.height_sigma_m * n01(rng);
    h.stem_length_variance_m2 = options_.height_sigma_m * options_.height_sigma_m;
    h.score = 0.3;
    h.camera_ids = {"cam0", "cam1", "cam2"};
    f.input.hypotheses.push_back(h);
    f.truth_ids.push_back(s.id);
  }
  std::poisson_distribution<int> clutter(options_.clutter_per_frame);
  const int n_clutter = options_.clutter_per_frame > 0 ? clutter(rng) : 0;
  for (int c = 0; c < n_clutter; ++c) {
    Hypothesis h;
    h.base_rig = Eigen::Vector2d(options_.view_x_min_m + u01(rng) * (options_.view_x_max_m - options_.view_x_min_m),
                                 options_.view_y_min_m + u01(rng) * (options_.view_y_max_m - options_.view_y_min_m));
    h.base_covariance_m2 = Eigen::Matrix2d::Identity() * options_.base_sigma_m * options_.base_sigma_m * 4;
    h.stem_length_m = 0.1 + 0.2 * u01(rng);
    h.stem_length_variance_m2 = options_.height_sigma_m * options_.height_sigma_m * 4;
    h.score = 0.5;
    f.input.hypotheses.push_back(h);
    f.truth_ids.push_back(-1);
  }

  // Rig velocity in its own frame over the last frame interval (wheel odometry measures distance
  // per interval), with noise.
  if (index > 0) {
    f.velocity_rig_m_s = (TruePose(index).translation() - TruePose(index - 1).translation()).head<2>() / dt;
  } else {
    f.velocity_rig_m_s = Eigen::Vector2d(Speed(0), 0);
  }
  if (options_.odometry) {
    Odometry o;
    o.velocity_rig_m_s = f.velocity_rig_m_s + options_.odometry_sigma_m_s * Eigen::Vector2d(n01(rng), n01(rng));
    o.velocity_covariance_m2_s2 = Eigen::Matrix2d::Identity() * options_.odometry_sigma_m_s * options_.odometry_sigma_m_s;
    f.input.odometry = o;
  }
  if (options_.ground_images) {
    GroundImage g;
    g.grid = Grid();
    g.image = RenderGround(f.T_field_rig, visible_rig, visible_heights);
    f.input.ground = g;
  }
  return f;
}

}  // namespace asparagus::tracker::testing
