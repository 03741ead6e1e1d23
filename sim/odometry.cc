#include "sim/odometry.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace asparagus::sim {
namespace {

// The true velocity (rig frame of the pose before) and yaw rate between the two poses around t.
std::pair<Eigen::Vector2d, double> TrueMotion(const std::vector<std::pair<TimeNs, Pose3>>& poses, TimeNs t) {
  auto after = std::upper_bound(poses.begin(), poses.end(), t,
                                [](TimeNs x, const std::pair<TimeNs, Pose3>& p) { return x < p.first; });
  if (after == poses.end()) --after;
  if (after == poses.begin()) ++after;
  const auto before = std::prev(after);
  const double dt = ToSeconds(after->first - before->first);
  const Pose3 delta = before->second.inverse() * after->second;
  const Eigen::Vector2d v = delta.translation().head<2>() / dt;
  const double yaw_rate = std::atan2(delta.linear()(1, 0), delta.linear()(0, 0)) / dt;
  return {v, yaw_rate};
}

}  // namespace

std::string OdometryModel::Problems() const {
  std::string p;
  auto need = [&](bool ok, const char* what) {
    if (!ok) p += std::string(what) + "\n";
  };
  need(rate_hz > 0 && rate_hz <= 10000, "rate_hz must be in (0, 10000]");
  need(latency_min_s >= 0 && latency_max_s >= latency_min_s && latency_max_s <= 10, "latency must be 0 <= min <= max <= 10 s");
  need(noise_m_s >= 0, "noise_m_s must be >= 0");
  need(claimed_sigma_m_s > 0, "claimed_sigma_m_s must be > 0");
  need(std::abs(scale_error) < 1, "scale_error must be within (-1, 1)");
  need(std::isfinite(bias_m_s), "bias_m_s must be finite");
  need(slip_bursts_per_s >= 0, "slip_bursts_per_s must be >= 0");
  need(slip_min >= 0 && slip_max >= slip_min && slip_max < 10, "slip must be 0 <= min <= max < 10");
  need(slip_min_s > 0 && slip_max_s >= slip_min_s, "slip duration must be 0 < min <= max");
  return p;
}

std::vector<OdometrySample> SimulateOdometry(const std::vector<std::pair<TimeNs, Pose3>>& T_field_rig,
                                             const OdometryModel& model) {
  if (const std::string p = model.Problems(); !p.empty()) throw std::invalid_argument("OdometryModel: " + p);
  if (T_field_rig.size() < 2) throw std::invalid_argument("SimulateOdometry: needs at least two poses");
  for (size_t i = 1; i < T_field_rig.size(); ++i) {
    if (T_field_rig[i].first <= T_field_rig[i - 1].first) {
      throw std::invalid_argument("SimulateOdometry: pose stamps must increase");
    }
  }
  std::mt19937_64 rng(model.seed);
  std::normal_distribution<double> noise(0, 1);
  std::uniform_real_distribution<double> unit(0, 1);
  const TimeNs first = T_field_rig.front().first, last = T_field_rig.back().first;
  const TimeNs period = std::max<TimeNs>(1, FromSeconds(1 / model.rate_hz));
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };
  // Slip bursts: [begin, end) and the fraction.
  std::vector<std::pair<std::pair<TimeNs, TimeNs>, double>> bursts;
  if (model.slip_bursts_per_s > 0) {
    std::exponential_distribution<double> gap(model.slip_bursts_per_s);
    for (TimeNs t = first + FromSeconds(gap(rng)); t < last; t += FromSeconds(gap(rng))) {
      const TimeNs end = t + FromSeconds(uniform(model.slip_min_s, model.slip_max_s));
      bursts.push_back({{t, end}, uniform(model.slip_min, model.slip_max)});
      t = end;
    }
  }
  std::vector<OdometrySample> samples;
  size_t burst = 0;
  for (TimeNs t = first; t <= last; t += period) {
    const auto [v, yaw_rate] = TrueMotion(T_field_rig, t);
    while (burst < bursts.size() && bursts[burst].first.second <= t) ++burst;
    const bool slipping = burst < bursts.size() && bursts[burst].first.first <= t;
    const double gain = (1 + model.scale_error) * (1 + (slipping ? bursts[burst].second : 0));
    OdometrySample s;
    s.stamp_ns = t;
    s.arrival_ns = t + FromSeconds(uniform(model.latency_min_s, model.latency_max_s));
    s.velocity_m_s = gain * v + Eigen::Vector2d(model.bias_m_s, 0) +
                     model.noise_m_s * Eigen::Vector2d(noise(rng), noise(rng));
    s.yaw_rate_rad_s = yaw_rate;
    s.velocity_variance = model.claimed_sigma_m_s * model.claimed_sigma_m_s;
    s.slipping = slipping;
    samples.push_back(s);
  }
  return samples;
}

}  // namespace asparagus::sim
