#include "tracker_node/tracker.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "common/config.h"
#include "common/config/rig.pb.h"
#include "tracker_node/internal/kalman_stages.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {

std::string TrackerOptions::Problems() const {
  std::ostringstream out;
  out << EgoMotionProblems(ego_motion) << ConfigRuleProblems(tracking, "tracking");
  const config::TrackingConfig& t = tracking;
  if (!(t.birth_gate_chi2() >= t.gate_chi2())) {
    out << "tracking: birth_gate_chi2: must be >= gate_chi2 (" << t.gate_chi2() << "), got " << t.birth_gate_chi2() << "\n";
  }
  // The rig's values, when set in code rather than by ToTrackerRig from a validated rig.
  auto positive = [&](const char* name, double v) {
    if (!(v > 0) || !std::isfinite(v)) out << "rig: " << name << " must be > 0, is " << v << "\n";
  };
  positive("harvest_min_m", rig.harvest_min_m);
  if (!(rig.harvest_max_m > rig.harvest_min_m)) out << "rig: harvest_max_m must be greater than harvest_min_m\n";
  if (!(rig.cut_height_m >= 0) || !std::isfinite(rig.cut_height_m)) out << "rig: cut_height_m must be >= 0, is " << rig.cut_height_m << "\n";
  positive("cycle_time_s", rig.cycle_time_s);
  if (!(rig.view_x_max_m > rig.view_x_min_m)) out << "rig: view_x_max_m must be greater than view_x_min_m\n";
  if (!std::isfinite(rig.cutter_x_m)) out << "rig: cutter_x_m must be finite\n";
  return out.str();
}

TrackerRig ToTrackerRig(const config::Rig& rig) {
  TrackerRig r;
  r.harvest_min_m = rig.harvest_window().min_height_m();
  r.harvest_max_m = rig.harvest_window().max_height_m();
  r.cutter_x_m = rig.cutter().x_m();
  r.cut_height_m = rig.cutter().cut_height_m();
  r.cycle_time_s = rig.cutter().cycle_time_s();
  r.view_x_min_m = rig.ground_region().x_min_m();
  r.view_x_max_m = rig.ground_region().x_max_m();
  return r;
}

TrackerOptions ToTrackerOptions(const config::TrackerNodeConfig& config, const config::Rig& rig) {
  return TrackerOptions{config.ego_motion(), config.tracking(), ToTrackerRig(rig)};
}

namespace {


std::string CheckHypothesis(const Hypothesis& h) {
  if (!h.base_rig.allFinite()) return "base_rig is not finite";
  if (!h.base_covariance_m2.allFinite()) return "base_covariance_m2 is not finite";
  const Eigen::Matrix2d& c = h.base_covariance_m2;
  if (std::abs(c(0, 1) - c(1, 0)) > 1e-9 * (std::abs(c(0, 0)) + std::abs(c(1, 1))) + 1e-18) {
    return "base_covariance is not symmetric";
  }
  if (!(c(0, 0) > 0 && c(1, 1) > 0 && c.determinant() > 0)) return "base_covariance is not positive definite";
  if (!std::isfinite(h.stem_length_m)) return "stem_length_m is not finite";
  if (!(h.stem_length_variance_m2 > 0) || !std::isfinite(h.stem_length_variance_m2)) return "stem_length_variance_m2 must be > 0";
  if (!std::isfinite(h.score)) return "score is not finite";
  return {};
}

double LargestEigenvalue(const Eigen::Matrix2d& m) {
  const double mean = 0.5 * (m(0, 0) + m(1, 1));
  const double half = 0.5 * (m(0, 0) - m(1, 1));
  return mean + std::sqrt(half * half + m(0, 1) * m(1, 0));
}

Pose3 PlanarPose(const Eigen::Vector2d& t, double yaw) {
  Pose3 pose = Pose3::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(t.x(), t.y(), 0);
  return pose;
}

// Below this forward speed no time at the cutter can be given, m/s.
constexpr double kMinForwardSpeed = 1e-3;

}  // namespace

Tracker::~Tracker() = default;
Tracker::Tracker(const Tracker&) = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(const Tracker&) = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

Tracker::Tracker(const TrackerOptions& options) : options_(options), flow_([&] {
  const std::string problems = options.Problems();
  if (!problems.empty()) throw std::invalid_argument("Tracker options:\n" + problems);
  return options.ego_motion;
}()), odometry_gate_(options.ego_motion.odometry_gate_chi2(), static_cast<int>(options.ego_motion.odometry_gate_steps())) {}

EgoMotion Tracker::EstimateMotion(const StepInput& input, double dt) {
  EgoMotion m;
  const config::EgoMotionConfig& e = options_.ego_motion;
  const double floor2 = e.min_sigma_m() * e.min_sigma_m();
  PlanarMotion predicted;
  predicted.translation_m = velocity_m_s_ * dt;
  const double sigma_pred = e.max_acceleration_m_s2() * dt * dt;
  predicted.covariance_m2 = Eigen::Matrix2d::Identity() * (sigma_pred * sigma_pred + floor2);

  std::optional<PlanarMotion> flow;
  if (input.ground) {
    // The flow spans the steps since the last image (more than one when images were dropped);
    // subtract what those steps already applied.
    m.flow = flow_.Update(*input.ground, since_image_m_ + predicted.translation_m);
    if (m.flow.ok) {
      PlanarMotion f = m.flow.motion;
      f.translation_m -= since_image_m_;
      flow = f;
    }
  }
  std::optional<PlanarMotion> odometry;
  if (input.odometry) {
    PlanarMotion o;
    o.translation_m = input.odometry->velocity_rig_m_s * dt;
    o.covariance_m2 = input.odometry->velocity_covariance_m2_s2 * dt * dt + Eigen::Matrix2d::Identity() * floor2;
    odometry = o;
  }

  switch (e.source()) {
    case config::FUSE:
      m.odometry_rejected = flow && odometry && odometry_gate_.Reject(*flow, *odometry);
      if (m.odometry_rejected) odometry.reset();
      if (flow && odometry) {
        m.motion = FuseMotions(*flow, *odometry);
      } else if (flow) {
        m.motion = *flow;
      } else if (odometry) {
        m.motion = *odometry;
      }
      m.flow_ok = flow.has_value();
      m.odometry_used = odometry.has_value();
      break;
    case config::PREFER_ODOMETRY:
      if (odometry) {
        m.motion = *odometry;
        m.odometry_used = true;
      } else if (flow) {
        m.motion = *flow;
        m.flow_ok = true;
      }
      break;
    case config::PREFER_FLOW:
      if (flow) {
        m.motion = *flow;
        m.flow_ok = true;
      } else if (odometry) {
        m.motion = *odometry;
        m.odometry_used = true;
      }
      break;
    case config::MOTION_SOURCE_UNSPECIFIED:  // refused by the schema's rules (Problems)
      break;
  }
  if (!m.flow_ok && !m.odometry_used) {
    m.motion = predicted;
    m.predicted = true;
  }
  if (input.odometry && m.odometry_used) m.yaw_rad = input.odometry->yaw_rate_rad_s * dt;
  if (dt > 0 && !m.predicted) {
    // The first measured velocity is taken as it is; later ones are low-passed (odometry and
    // flow jitter would otherwise move the time at the cutter by tens of milliseconds).
    const Eigen::Vector2d v = m.motion.translation_m / dt;
    const double alpha = have_velocity_ ? dt / (options_.tracking.speed_time_constant_s() + dt) : 1.0;
    velocity_m_s_ += alpha * (v - velocity_m_s_);
    have_velocity_ = true;
  }
  since_image_m_ = input.ground ? Eigen::Vector2d::Zero() : Eigen::Vector2d(since_image_m_ + m.motion.translation_m);
  m.velocity_m_s = velocity_m_s_;
  return m;
}

Decision Tracker::Decide(double height_m) const {
  if (height_m > options_.rig.harvest_max_m) return Decision::kDiscard;
  if (height_m > options_.rig.harvest_min_m) return Decision::kHarvest;
  return Decision::kLeave;
}

HarvestTarget Tracker::MakeTarget(const internal::KalmanTrack& track, TimeNs stamp, bool uncertain, const EgoMotion& motion) {
  HarvestTarget t;
  t.trigger_stamp_ns = stamp;
  t.track_id = track.id;
  // A spear whose height was only ever bounded from below is at least as tall as the bound.
  const double height = std::max(track.x.z(), track.height_floor_m);
  t.decision = Decide(height);
  const Eigen::Vector3d base_field(track.x.x(), track.x.y(), 0);
  t.cut_point_field = base_field + Eigen::Vector3d(0, 0, options_.rig.cut_height_m);
  t.cut_point_rig = T_field_rig_.inverse() * base_field + Eigen::Vector3d(0, 0, options_.rig.cut_height_m);
  t.stem_length_m = height;
  t.stem_length_sigma_m = std::sqrt(track.P(2, 2));
  const Eigen::Matrix2d R = T_field_rig_.linear().topLeftCorner<2, 2>();
  t.base_covariance_m2 = R.transpose() * track.P.topLeftCorner<2, 2>() * R;
  t.uncertain = uncertain;

  const double speed = motion.velocity_m_s.x();
  if (speed > kMinForwardSpeed) {
    t.expected_at_cutter_ns = stamp + FromSeconds((t.cut_point_rig.x() - options_.rig.cutter_x_m) / speed);
  }
  if (t.decision != Decision::kLeave) {
    // Gaps along the direction of travel, in time at the current speed: one cutter needs a
    // cycle per spear.
    const Eigen::Vector2d heading = R.col(0);
    const Eigen::Vector2d p = base_field.head<2>();
    if (speed > kMinForwardSpeed) {
      for (const Eigen::Vector2d& s : scheduled_cuts_field_) {
        if (std::abs(heading.dot(p - s)) / speed < options_.rig.cycle_time_s) t.reachable = false;
      }
    }
    if (t.reachable) scheduled_cuts_field_.push_back(p);
  }
  return t;
}

void Tracker::CheckInput(const StepInput& input) const {
  if (last_stamp_ && input.stamp <= *last_stamp_) {
    throw std::invalid_argument("Tracker::Step: stamp " + std::to_string(input.stamp) +
                                " ns is not after the previous step's " + std::to_string(*last_stamp_) + " ns");
  }
  for (size_t i = 0; i < input.hypotheses.size(); ++i) {
    const std::string problem = CheckHypothesis(input.hypotheses[i]);
    if (!problem.empty()) {
      throw std::invalid_argument("Tracker::Step: hypothesis " + std::to_string(i) + ": " + problem);
    }
  }
  if (input.odometry && (!input.odometry->velocity_rig_m_s.allFinite() ||
                         !input.odometry->velocity_covariance_m2_s2.allFinite() ||
                         !std::isfinite(input.odometry->yaw_rate_rad_s))) {
    throw std::invalid_argument("Tracker::Step: odometry has non-finite values");
  }
  if (input.ground) {
    const GroundImage& g = *input.ground;
    if (g.image.type() != CV_8UC1 || g.image.cols != g.grid.width_px || g.image.rows != g.grid.height_px) {
      throw std::invalid_argument("Tracker::Step: the ground image must be CV_8UC1 and match its grid's size");
    }
  }
}

StepResult Tracker::Step(const StepInput& input) {
  CheckInput(input);
  const double dt = last_stamp_ ? ToSeconds(input.stamp - *last_stamp_) : 0.0;
  last_stamp_ = input.stamp;

  StepResult result;
  result.stamp = input.stamp;
  result.ego_motion = EstimateMotion(input, dt);
  const EgoMotion& motion = result.ego_motion;
  T_field_rig_ = T_field_rig_ * PlanarPose(motion.motion.translation_m, motion.yaw_rad);
  result.T_field_rig = T_field_rig_;
  internal::RigFrame frame;
  frame.R = T_field_rig_.linear().topLeftCorner<2, 2>();
  frame.t_field = T_field_rig_.translation().head<2>();

  const config::TrackingConfig& t = options_.tracking;
  internal::Predict(frame.R * motion.motion.covariance_m2 * frame.R.transpose(), t.process_position_sigma_m(),
                    t.process_height_sigma_m(), &tracks_);
  const std::vector<internal::Measurement> measurements =
      internal::Measure(input.hypotheses, frame, t.max_score(), &result.hypotheses_rejected);
  result.hypotheses_used = static_cast<int>(measurements.size());
  const internal::Association association =
      internal::Associate(tracks_, measurements, t.gate_chi2(), t.birth_gate_chi2());
  internal::Update(measurements, association, &tracks_);
  const double birth_x_min = options_.rig.view_x_min_m + t.exit_margin_m();
  result.births = internal::Births(measurements, association, frame, birth_x_min, &next_id_, &tracks_);
  DecideAndPrune(input.stamp, motion, frame, &result);
  ForgetPassedCuts(frame);
  result.tracks = internal::Report(tracks_, frame);
  return result;
}

void Tracker::DecideAndPrune(TimeNs stamp, const EgoMotion& motion, const internal::RigFrame& frame,
                             StepResult* result) {
  const config::TrackingConfig& t = options_.tracking;
  const double birth_x_min = options_.rig.view_x_min_m + t.exit_margin_m();
  const int confirm_frames = static_cast<int>(t.confirm_frames());
  const int max_missed_tentative = static_cast<int>(t.max_missed_tentative());
  const int max_missed_confirmed = static_cast<int>(t.max_missed_confirmed());
  std::vector<internal::KalmanTrack> kept;
  kept.reserve(tracks_.size());
  for (internal::KalmanTrack& track : tracks_) {
    const Eigen::Vector2d base_rig = frame.ToRig(track.x.head<2>());
    if (track.state == TrackState::kTentative && track.associated >= confirm_frames) {
      track.state = TrackState::kConfirmed;
    }
    if (track.state == TrackState::kConfirmed) {
      const bool known = std::sqrt(track.P(2, 2)) < t.decision_height_sigma_m();
      const bool leaving = base_rig.x() < birth_x_min;
      if (known || leaving) {
        HarvestTarget target = MakeTarget(track, stamp, !known, motion);
        track.decision = target.decision;
        track.state = TrackState::kDecided;
        result->targets.push_back(target);
      }
    }
    bool remove = base_rig.x() < options_.rig.view_x_min_m ||
                  LargestEigenvalue(track.P.topLeftCorner<2, 2>()) > t.max_position_sigma_m() * t.max_position_sigma_m();
    // A decided track coasts until it leaves the view, so that its spear, seen again after an
    // occlusion, does not start a second track and a second target.
    if (track.state == TrackState::kTentative) remove = remove || track.missed > max_missed_tentative;
    if (track.state == TrackState::kConfirmed) remove = remove || track.missed > max_missed_confirmed;
    if (remove) {
      ++result->deletions;
    } else {
      kept.push_back(track);
    }
  }
  tracks_.swap(kept);
}

void Tracker::ForgetPassedCuts(const internal::RigFrame& frame) {
  // Scheduled cuts well behind the cutter can no longer conflict with anything.
  const Eigen::Vector2d heading = frame.R.col(0);
  std::vector<Eigen::Vector2d> pending;
  for (const Eigen::Vector2d& s : scheduled_cuts_field_) {
    if (heading.dot(s - frame.t_field) > options_.rig.cutter_x_m - 1.0) pending.push_back(s);
  }
  scheduled_cuts_field_.swap(pending);
}

}  // namespace asparagus::tracker
