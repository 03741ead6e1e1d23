// The online calibrator: buffers the rig's features instant by instant, solves, checks, keeps the
// last good calibration, and watches it for a knocked camera. Pure: time is the instants' stamps.
//
// Bounded recovery: a knocked camera is declared after `drift_confirm_instants` consecutive
// suspect instants and re-solved alone from the instants since the first suspect one, as soon as
// max(drift_confirm_instants, recovery_instants) of them are in: the corrected calibration comes
// that many feature instants after the knock (plus one solve, well under a second for a few
// instants). With the deployed 5 Hz features and 2 and 3 instants: 0.6 s.
//
// Averaging: each accepted full solve is expressed in the same rig frame (ground z = 0, x along
// the travel, the cameras' centroid where the nominal rig puts it), so the published calibration
// is the mean of the last `average_solves` of them (translations, rotations by the sign-aligned
// quaternion mean, ground normals and heights); a recovery or a sustained jump restarts the mean
// from that solve. A persisted start counts as one solve.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "common/features.h"
#include "calib_node/solver.h"
#include "common/config/rig.pb.h"

namespace asparagus::calib {

struct Update {
  enum class Kind {
    kBuffered,  // nothing decided yet
    kAccepted,  // a new calibration version: current() is it
    kRejected,  // a solve failed or failed the checks: current() is unchanged; message says why
  };
  Kind kind = Kind::kBuffered;
  std::string message;
};

struct Diagnostics {
  std::string state;  // "calibrating", "monitoring" or "recovering <camera>"
  std::string last_rejection;
  int rejections = 0;
  int accepted = 0;
  int dropped_features = 0;            // camera messages of an instant that were unusable
  std::string last_dropped_reason;
  std::vector<PairError> last_epipolar;  // of the current calibration at the last instant
};

class Calibrator {
 public:
  // `start`: the persisted last good calibration, if any (else the rig's nominal, version 0).
  // Throws std::invalid_argument when the options' scale cameras are not in the rig.
  Calibrator(const config::Rig& rig, const config::CalibSolveOptions& options,
             std::optional<Calibration> start = std::nullopt);

  // One trigger instant of features (any subset of the cameras).
  Update AddInstant(const InstantFeatures& instant);

  const Calibration& current() const { return current_; }
  const Diagnostics& diagnostics() const { return diagnostics_; }
  // The camera being recovered, or -1.
  int recovering() const { return recovering_; }

 private:
  // The solve of the buffered instants: the full one, or (recover_camera >= 0) that camera's alone.
  SolveProblem Problem(int recover_camera) const;
  // A camera that sent no features in the instants and must take part, named.
  std::optional<std::string> SilentCamera(const std::vector<InstantFeatures>& instants, int recover_camera) const;
  Update SolveBuffered(int recover_camera);
  // The next version from a solution that passed the checks (averaged with the pool).
  Update Accept(const Solution& solution, TimeNs stamp, int recover_camera);
  // The solution's problem, or nullopt: its quality figures, then its change from the current
  // calibration (a change beyond a knock passes once sustain_solves agree; accepted_jump_ says so).
  std::optional<std::string> Check(const Solution& solution);
  std::optional<std::string> CheckQuality(const Solution& solution) const;
  Update Reject(std::string reason);
  void WatchDrift(const InstantFeatures& instant);

  config::CalibSolveOptions options_;
  RigCameras cameras_;
  std::vector<Pose3> nominal_;
  Eigen::Vector2d nominal_centroid_xy_ = Eigen::Vector2d::Zero();
  int scale_a_ = 0, scale_b_ = 1;
  double baseline_m_ = 0;
  Calibration current_;
  std::vector<InstantFeatures> buffer_;
  // Drift watch: the suspect camera, its consecutive suspect instants, and those instants.
  int suspect_ = -1;
  std::vector<InstantFeatures> suspect_instants_;
  int recovering_ = -1;
  // A jump beyond a knock, waiting for agreeing solves.
  std::optional<Solution> pending_;
  int pending_count_ = 0;
  bool accepted_jump_ = false;  // set by Check: the solution passed as a sustained jump
  // The calibrations averaged into current_ (at most options_.average_solves()), oldest first.
  std::vector<Calibration> pool_;
  Diagnostics diagnostics_;
};

}  // namespace asparagus::calib
