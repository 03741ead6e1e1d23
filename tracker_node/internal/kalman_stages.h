// The stages of one tracker step (Tracker::Step), each a function of small structs so that it can
// be tested alone. Internal to the tracker library: its API is tracker_node/tracker.h.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/harvest_target.h"
#include "common/hypothesis.h"
#include "common/track.h"

namespace asparagus::tracker::internal {

// One spear's Kalman filter: the paper's state (base x, y in the field frame, stem length l).
struct KalmanTrack {
  uint64_t id = 0;
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  TrackState state = TrackState::kTentative;
  Decision decision = Decision::kNone;
  int associated = 1;
  int missed = 0;
  int age = 0;                  // steps since birth
  double height_floor_m = 0;    // the largest lower bound on the stem length received
};

// The rig's pose in the field frame at this step, in the plane: p_field = R p_rig + t_field.
struct RigFrame {
  Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t_field = Eigen::Vector2d::Zero();
  Eigen::Vector2d ToRig(const Eigen::Vector2d& p_field) const { return R.transpose() * (p_field - t_field); }
};

// A hypothesis in the field frame, as the filter takes it.
struct Measurement {
  Eigen::Vector3d z = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  double height_floor_m = 0;  // a lower bound on the stem length, 0 when the length is measured
};

// The variance given to a measurement that says nothing about the stem length (m^2).
inline constexpr double kUninformativeHeightVariance = 1.0;

// Spears stand still in the field: this step's ego-motion uncertainty (the paper's Q_k, field
// axes, m^2) and the process noise grow every track's covariance.
void Predict(const Eigen::Matrix2d& motion_covariance_field_m2, double process_position_sigma_m,
             double process_height_sigma_m, std::vector<KalmanTrack>* tracks);

// The hypotheses scoring at most `max_score`, in the field frame; *rejected counts the others.
// A lower bound on the stem length (arms cut off by their tiles) carries no length: it only
// raises the track's floor, since averaging bounds would pull the length down.
std::vector<Measurement> Measure(const std::vector<Hypothesis>& hypotheses, const RigFrame& frame, double max_score,
                                 int* rejected);

struct Association {
  std::vector<int> measurement_of_track;  // per track, its measurement, or -1
  std::vector<char> near_track;           // per measurement: within the birth gate of some track
  std::vector<char> used;                 // per measurement: assigned to a track
};

// Gated squared Mahalanobis distances, then one global assignment, so that two spears a few
// centimetres apart cannot trade hypotheses as greedy nearest neighbours would.
Association Associate(const std::vector<KalmanTrack>& tracks, const std::vector<Measurement>& measurements,
                      double gate_chi2, double birth_gate_chi2);

// The Kalman update of each associated track (Joseph form), and the missed count of the others.
void Update(const std::vector<Measurement>& measurements, const Association& association,
            std::vector<KalmanTrack>* tracks);

// New tracks from the measurements left over: not one near a track (a second view of that spear,
// or its noise tail; a second track would give a second target), nor one that is already past
// `birth_x_min_m` (rig x, where decisions are forced). Returns the number born.
int Births(const std::vector<Measurement>& measurements, const Association& association, const RigFrame& frame,
           double birth_x_min_m, uint64_t* next_id, std::vector<KalmanTrack>* tracks);

// The live tracks as the contract reports them.
std::vector<Track> Report(const std::vector<KalmanTrack>& tracks, const RigFrame& frame);

}  // namespace asparagus::tracker::internal
