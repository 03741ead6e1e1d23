// The spear tracker (issue 6, paper section 3.3 and Algorithm 1, procedure 4): ego-motion, one
// Kalman filter per spear with state (x, y, l), global association, decisions and harvest targets.
// Pure: time, hypotheses, images and odometry are inputs of Step; replays are bit-identical.
//
// Frames: hypotheses come in the rig frame (common/FRAMES.md); tracks live in the field frame,
// whose origin and axes are the rig's at the first step; T_field_rig integrates the ego-motion.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "common/harvest_target.h"
#include "common/hypothesis.h"
#include "common/odometry.h"
#include "common/time.h"
#include "common/track.h"
#include "tracker_node/ego_motion.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::config {
class Rig;
}  // namespace asparagus::config
namespace asparagus::tracker::proto {
class TrackerState;
}  // namespace asparagus::tracker::proto
namespace asparagus::tracker::internal {  // the step's stages (internal/kalman_stages.h), not the API
struct KalmanTrack;
struct RigFrame;
}  // namespace asparagus::tracker::internal

namespace asparagus::tracker {

// What the tracker takes from the rig (config::Rig), not from its own config: the harvest window,
// the cutter and the ground region's extent along x (rig frame), metres and seconds.
struct TrackerRig {
  double harvest_min_m = 0.20;  // taller than this and at most harvest_max_m: harvest
  double harvest_max_m = 0.25;  // taller: discard
  double cutter_x_m = -0.8;
  double cut_height_m = 0.02;
  double cycle_time_s = 0.3;    // the cutter's, per spear
  double view_x_min_m = -0.5;   // the trailing edge: tracks are decided before it, deleted past it
  double view_x_max_m = 0.5;
};

// The TrackerRig of a rig (validated by LoadRig).
TrackerRig ToTrackerRig(const config::Rig& rig);

struct TrackerOptions {
  // Every option of the tracker, each defined once with its unit, rule and default in
  // tracker_node_config.proto; a field left unset takes its default.
  config::EgoMotionConfig ego_motion;
  config::TrackingConfig tracking;
  TrackerRig rig;

  // Empty when usable, otherwise every problem, one per line: the schema's rules (CheckConfigRules)
  // and those it cannot state (birth_gate_chi2 >= gate_chi2, an odd window, the rig's ordering).
  std::string Problems() const;
  // Every option, one "name=value" line each in the schema's field order, unset fields at their
  // default, doubles exact (%a): what a checkpoint is tied to.
  std::string Key() const;
};

// The options of a tracker_node config (its ego_motion and tracking) and its rig.
TrackerOptions ToTrackerOptions(const config::TrackerNodeConfig& config, const config::Rig& rig);

// Everything known at one trigger instant.
struct StepInput {
  TimeNs stamp = 0;  // trigger instant; strictly increasing from step to step
  std::vector<Hypothesis> hypotheses;
  // The fused ground image of this instant, for LK ego-motion; absent when not received.
  std::optional<GroundImage> ground;
  // The latest odometry, when the rig publishes it.
  std::optional<Odometry> odometry;
};

// The motion used for one step (the paper's U_k and its covariance).
struct EgoMotion {
  PlanarMotion motion;       // in the previous rig frame
  double yaw_rad = 0;        // from odometry only
  bool flow_ok = false;
  bool odometry_used = false;
  bool odometry_rejected = false;  // present, but left out by the OdometryGate
  bool predicted = false;    // neither flow nor odometry: constant speed
  FlowResult flow;
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();  // rig frame, low-passed, after this step
};

struct StepResult {
  TimeNs stamp = 0;
  Pose3 T_field_rig = Pose3::Identity();
  EgoMotion ego_motion;
  std::vector<Track> tracks;           // every live track after the step
  std::vector<HarvestTarget> targets;  // decisions taken in this step
  int hypotheses_used = 0;
  int hypotheses_rejected = 0;  // score above tracking.max_score
  int births = 0;
  int deletions = 0;
};

class Tracker {
 public:
  // Throws std::invalid_argument listing the problems of `options`.
  explicit Tracker(const TrackerOptions& options);
  // Out of line: the tracks' type is the library's own (internal/kalman_stages.h).
  ~Tracker();
  Tracker(const Tracker&);
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(const Tracker&);
  Tracker& operator=(Tracker&&) noexcept;

  // One trigger instant. Throws std::invalid_argument, before changing any state, for a stamp not
  // after the previous one or a hypothesis with non-finite values or a covariance that is not
  // positive definite (naming the hypothesis and the problem).
  StepResult Step(const StepInput& input);

  const TrackerOptions& options() const { return options_; }
  const Pose3& T_field_rig() const { return T_field_rig_; }
  // The stamp of the last step, none before the first.
  std::optional<TimeNs> last_stamp() const { return last_stamp_; }

  // The whole state (tracker_checkpoint.proto), bit-exact: a Tracker with the same options that
  // restores it steps exactly as this one would (tracker_checkpoint.cc).
  proto::TrackerState Save() const;
  // Into a Tracker that has not stepped. Throws std::invalid_argument naming the reason (options
  // that differ from the saved ones, naming the first; a malformed state), leaving it unchanged.
  void Restore(const proto::TrackerState& state);
  // Track ids from `first` on (default 1), before the first step: a node that lost its checkpoint
  // starts them beyond its earlier life's, so that an id still names one spear. Throws
  // std::invalid_argument after a step or for 0.
  void StartIdsAt(uint64_t first);

 private:
  EgoMotion EstimateMotion(const StepInput& input, double dt);
  Decision Decide(double height_m) const;
  void CheckInput(const StepInput& input) const;
  HarvestTarget MakeTarget(const internal::KalmanTrack& track, TimeNs stamp, bool uncertain, const EgoMotion& motion);
  // Confirms, decides (a target each) and deletes tracks.
  void DecideAndPrune(TimeNs stamp, const EgoMotion& motion, const internal::RigFrame& frame, StepResult* result);
  void ForgetPassedCuts(const internal::RigFrame& frame);

  TrackerOptions options_;
  FlowEgoMotion flow_;
  OdometryGate odometry_gate_;
  Pose3 T_field_rig_ = Pose3::Identity();
  std::optional<TimeNs> last_stamp_;
  Eigen::Vector2d velocity_m_s_ = Eigen::Vector2d::Zero();
  bool have_velocity_ = false;
  // Motion applied by steps since the last ground image (dropped images), previous rig frame.
  Eigen::Vector2d since_image_m_ = Eigen::Vector2d::Zero();
  std::vector<internal::KalmanTrack> tracks_;
  uint64_t next_id_ = 1;
  // Field positions of the cuts scheduled so far (reachable harvest and discard targets).
  std::vector<Eigen::Vector2d> scheduled_cuts_field_;
};

}  // namespace asparagus::tracker
