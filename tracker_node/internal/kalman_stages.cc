#include "tracker_node/internal/kalman_stages.h"

#include <limits>

#include "tracker_node/assignment.h"

namespace asparagus::tracker::internal {

void Predict(const Eigen::Matrix2d& motion_covariance_field_m2, double process_position_sigma_m,
             double process_height_sigma_m, std::vector<KalmanTrack>* tracks) {
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  Q.topLeftCorner<2, 2>() =
      motion_covariance_field_m2 + Eigen::Matrix2d::Identity() * process_position_sigma_m * process_position_sigma_m;
  Q(2, 2) = process_height_sigma_m * process_height_sigma_m;
  for (KalmanTrack& track : *tracks) {
    track.P += Q;
    ++track.age;
  }
}

std::vector<Measurement> Measure(const std::vector<Hypothesis>& hypotheses, const RigFrame& frame, double max_score,
                                 int* rejected) {
  const Eigen::Matrix2d Rt = frame.R.transpose();
  std::vector<Measurement> measurements;
  measurements.reserve(hypotheses.size());
  for (const Hypothesis& h : hypotheses) {
    if (h.score > max_score) {
      ++*rejected;
      continue;
    }
    Measurement m;
    m.z.head<2>() = frame.R * h.base_rig + frame.t_field;
    m.z.z() = h.stem_length_m;
    m.R.setZero();
    m.R.topLeftCorner<2, 2>() = frame.R * h.base_covariance_m2 * Rt;
    m.R(2, 2) = h.stem_length_variance_m2;
    if (h.stem_length_is_lower_bound) {
      m.height_floor_m = h.stem_length_m;
      m.R(2, 2) = kUninformativeHeightVariance;
    }
    measurements.push_back(m);
  }
  return measurements;
}

Association Associate(const std::vector<KalmanTrack>& tracks, const std::vector<Measurement>& measurements,
                      double gate_chi2, double birth_gate_chi2) {
  const int nt = static_cast<int>(tracks.size());
  const int nm = static_cast<int>(measurements.size());
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd cost(nt, nm);
  Association a;
  a.near_track.assign(nm, 0);
  for (int i = 0; i < nt; ++i) {
    for (int j = 0; j < nm; ++j) {
      cost(i, j) = inf;
      const Eigen::Vector3d y = measurements[j].z - tracks[i].x;
      const Eigen::Matrix3d S = tracks[i].P + measurements[j].R;
      // d^2 >= |y|^2 / trace(S): most pairs are rejected without solving.
      if (y.squaredNorm() > birth_gate_chi2 * S.trace()) continue;
      const double d2 = y.dot(S.inverse() * y);
      if (d2 <= birth_gate_chi2) a.near_track[j] = 1;
      if (d2 <= gate_chi2) cost(i, j) = d2;
    }
  }
  a.measurement_of_track = SolveAssignment(cost, gate_chi2);
  a.used.assign(nm, 0);
  for (int j : a.measurement_of_track) {
    if (j >= 0) a.used[j] = 1;
  }
  return a;
}

void Update(const std::vector<Measurement>& measurements, const Association& association,
            std::vector<KalmanTrack>* tracks) {
  for (size_t i = 0; i < tracks->size(); ++i) {
    KalmanTrack& track = (*tracks)[i];
    const int j = association.measurement_of_track[i];
    if (j < 0) {
      ++track.missed;
      continue;
    }
    const Measurement& m = measurements[j];
    const Eigen::Matrix3d S = track.P + m.R;
    const Eigen::Matrix3d K = track.P * S.inverse();
    track.x += K * (m.z - track.x);
    const Eigen::Matrix3d I_K = Eigen::Matrix3d::Identity() - K;
    track.P = I_K * track.P * I_K.transpose() + K * m.R * K.transpose();
    track.height_floor_m = std::max(track.height_floor_m, m.height_floor_m);
    ++track.associated;
    track.missed = 0;
  }
}

int Births(const std::vector<Measurement>& measurements, const Association& association, const RigFrame& frame,
           double birth_x_min_m, uint64_t* next_id, std::vector<KalmanTrack>* tracks) {
  int born = 0;
  for (size_t j = 0; j < measurements.size(); ++j) {
    if (association.used[j] || association.near_track[j]) continue;
    if (frame.ToRig(measurements[j].z.head<2>()).x() < birth_x_min_m) continue;
    KalmanTrack track;
    track.id = (*next_id)++;
    track.x = measurements[j].z;
    track.P = measurements[j].R;
    track.height_floor_m = measurements[j].height_floor_m;
    tracks->push_back(track);
    ++born;
  }
  return born;
}

std::vector<Track> Report(const std::vector<KalmanTrack>& tracks, const RigFrame& frame) {
  std::vector<Track> report;
  report.reserve(tracks.size());
  for (const KalmanTrack& track : tracks) {
    Track r;
    r.id = track.id;
    r.state = track.state;
    r.base_field = track.x.head<2>();
    r.base_rig = frame.ToRig(r.base_field);
    r.base_covariance_m2 = track.P.topLeftCorner<2, 2>();
    r.stem_length_m = track.x.z();
    r.stem_length_variance_m2 = track.P(2, 2);
    r.associated_frames = track.associated;
    r.missed_frames = track.missed;
    r.decision = track.decision;
    report.push_back(r);
  }
  return report;
}

}  // namespace asparagus::tracker::internal
