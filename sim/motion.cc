#include "sim/motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"
#include "sim/random.h"

namespace asparagus::sim {
namespace {

constexpr double kDeg = M_PI / 180;

double SpeedAt(const MotionOptions& o, double t) {
  double v = o.speed_mps;
  for (const SpeedChange& c : o.speed_changes) {
    if (t <= c.time_s) continue;
    const double f = o.ramp_s > 0 ? std::min(1.0, (t - c.time_s) / o.ramp_s) : 1.0;
    v += (c.speed_mps - v) * f;
  }
  return v;
}

// A smooth random signal in [-1, 1]: three sines of 0.5-3 Hz with random phases.
struct Wobble {
  double f[3], phase[3];
  explicit Wobble(Rng& rng) {
    for (int i = 0; i < 3; ++i) {
      f[i] = rng.Uniform(0.5, 3.0);
      phase[i] = rng.Uniform(0, 2 * M_PI);
    }
  }
  double At(double t) const {
    double s = 0;
    for (int i = 0; i < 3; ++i) s += std::sin(2 * M_PI * f[i] * t + phase[i]);
    return s / 3;
  }
};

Eigen::Matrix3d RotationXyz(const Eigen::Vector3d& deg) {
  return (Eigen::AngleAxisd(deg.x() * kDeg, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(deg.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(deg.z() * kDeg, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

}  // namespace

std::string MotionOptions::Problems(int num_cameras) const {
  std::ostringstream out;
  auto check_speed = [&](double v) {
    if (!(v >= 0 && v <= 2.5)) out << "speed must be 0..2.5 m/s, is " << v << "\n";
  };
  check_speed(speed_mps);
  for (const SpeedChange& c : speed_changes) check_speed(c.speed_mps);
  if (!(ramp_s >= 0)) out << "ramp_s must be >= 0\n";
  if (!(drop_probability >= 0 && drop_probability < 1)) out << "drop_probability must be in [0, 1)\n";
  for (const Knock& k : knocks) {
    if (k.camera < 0 || k.camera >= num_cameras) out << "knock of camera " << k.camera << ": rig has " << num_cameras << " cameras\n";
  }
  for (const Drop& d : drops) {
    if (d.camera < 0 || d.camera >= num_cameras) out << "drop of camera " << d.camera << ": rig has " << num_cameras << " cameras\n";
  }
  return out.str();
}

TimeNs TriggerStamp(TimeNs start_ns, double rate_hz, int64_t index) {
  return start_ns + static_cast<TimeNs>(std::llround(static_cast<double>(index) * 1e9 / rate_hz));
}

std::vector<FrameState> MakeFrames(const config::Rig& rig, const MotionOptions& o, int64_t num_frames,
                                   uint64_t seed) {
  const int n_cam = rig.camera_size();
  const std::string problems = o.Problems(n_cam);
  if (!problems.empty()) throw std::invalid_argument("sim::MakeFrames: " + problems);
  if (num_frames < 0) throw std::invalid_argument("sim::MakeFrames: num_frames must be >= 0");
  if (!(rig.trigger_rate_hz() > 0)) throw std::invalid_argument("sim::MakeFrames: rig trigger_rate_hz must be > 0");

  Rng rng(Hash(seed, 0x6d6f74696f6eull));
  const Wobble height(rng), pitch(rng), roll(rng);
  std::vector<Pose3> nominal;
  for (const config::Camera& cam : rig.camera()) nominal.push_back(ToPose(cam.t_rig_cam()));

  std::vector<FrameState> frames;
  frames.reserve(num_frames);
  double x = o.start_x_m, t_prev = 0;
  for (int64_t i = 0; i < num_frames; ++i) {
    FrameState f;
    f.index = i;
    f.stamp_ns = TriggerStamp(o.start_stamp_ns, rig.trigger_rate_hz(), i);
    f.time_s = ToSeconds(f.stamp_ns - o.start_stamp_ns);
    // Travel by the trapezoid rule in 1 ms steps; speed changes are slow against that.
    const int steps = std::max(1, static_cast<int>(std::ceil((f.time_s - t_prev) / 1e-3)));
    const double dt = (f.time_s - t_prev) / steps;
    for (int k = 0; k < steps; ++k) {
      const double ta = t_prev + k * dt;
      x += 0.5 * (SpeedAt(o, ta) + SpeedAt(o, ta + dt)) * dt;
    }
    t_prev = f.time_s;
    f.T_field_rig = Pose3::Identity();
    f.T_field_rig.translation() = Eigen::Vector3d(x, 0, 0);
    if (o.bumps) {
      f.T_field_rig.translation().z() = o.bump_height_m * height.At(f.time_s);
      f.T_field_rig.linear() = RotationXyz({o.bump_angle_deg * roll.At(f.time_s), o.bump_angle_deg * pitch.At(f.time_s), 0});
    }
    f.T_rig_cam = nominal;
    for (const Knock& k : o.knocks) {
      if (f.time_s < k.time_s) continue;
      Pose3 delta = Pose3::Identity();
      delta.linear() = RotationXyz(k.rotation_deg);
      delta.translation() = k.translation_m;
      f.T_rig_cam[k.camera] = f.T_rig_cam[k.camera] * delta;
    }
    f.delivered.assign(n_cam, true);
    for (int c = 0; c < n_cam; ++c) {
      if (o.drop_probability > 0 && ToUnit(Hash(seed, 0x64726f70ull, c, i)) < o.drop_probability) f.delivered[c] = false;
    }
    for (const MotionOptions::Drop& d : o.drops) {
      if (d.frame_index == i) f.delivered[d.camera] = false;
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace asparagus::sim
