#include "calib_node/solver.h"

#include <algorithm>
#include <optional>

#include "calib_node/internal/bundle_adjustment.h"
#include "calib_node/internal/keypoints.h"
#include "calib_node/internal/matching.h"
#include "calib_node/internal/rig_frame.h"
#include "calib_node/internal/structure.h"
#include "calib_node/internal/tracks.h"
#include "common/rig.h"

namespace asparagus::calib {
namespace {

using namespace internal;

// One pass: matching guided by the problem's prior within window_px, tracks (fewer than
// `min_tracks` fail the pass), starting poses, bundle adjustment, the instants' grounds and the
// output rig frame.
Result<Solution> SolveOnce(const SolveProblem& problem, const std::vector<InstantFeatures>& instants,
                           const config::CalibSolveOptions& options, double window_px, size_t min_tracks,
                           const std::vector<std::optional<Pose3>>* initial_T_rig_world = nullptr) {
  using R = Result<Solution>;
  if (instants.empty()) return R::Failure("no instants to solve");
  std::vector<double> focal;
  for (const CameraModel& m : problem.cameras.models) focal.push_back(FocalPx(m));

  const Images images = NormaliseImages(problem.cameras, instants);
  MatchGraph graph = MatchAll(images, problem.prior_T_rig_cam, focal, window_px, options);
  std::vector<Track> tracks = BuildTracks(images, graph.sets);
  if (tracks.size() < min_tracks) {
    return R::Failure("only " + std::to_string(tracks.size()) + " feature tracks from " +
                      std::to_string(instants.size()) + " instants (need " + std::to_string(min_tracks) + ")");
  }
  const Result<Poses> start = InitialPoses(images, problem.prior_T_rig_cam, focal, &graph, initial_T_rig_world, &tracks);
  if (!start.ok()) return R::Failure(start.reason());
  const Gauge gauge{problem.held, problem.scale_a, problem.scale_b, problem.baseline_m};
  const Result<Adjusted> adjusted = BundleAdjust(start.value(), focal, gauge, problem.cameras.ids, options, &tracks);
  if (!adjusted.ok()) return R::Failure(adjusted.reason());
  const Reprojection reprojection = MeasureReprojection(adjusted.value(), focal, tracks);
  const Result<InstantGrounds> grounds = FitInstantGrounds(adjusted.value(), tracks, options);
  if (!grounds.ok()) return R::Failure(grounds.reason());
  const OutputFrame frame =
      DeriveOutputFrame(adjusted.value(), grounds.value(), gauge.full(), problem.centroid_xy_m, options);
  const int points_used = static_cast<int>(std::count_if(tracks.begin(), tracks.end(), [](const Track& t) { return t.valid; }));
  return Express(adjusted.value(), grounds.value(), frame, reprojection, problem.cameras.ids, points_used);
}

}  // namespace

int RigCameras::Index(const std::string& id) const {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return static_cast<int>(i);
  }
  return -1;
}

RigCameras CamerasOf(const config::Rig& rig) {
  RigCameras cameras;
  for (const config::Camera& camera : rig.camera()) {
    cameras.ids.push_back(camera.id());
    cameras.models.push_back(ToCameraModel(camera));
  }
  return cameras;
}

Result<Solution> Solve(const SolveProblem& problem, const std::vector<InstantFeatures>& instants,
                       const config::CalibSolveOptions& options) {
  // Coarse: matches guided by the prior within match_window_px (wide enough for its error, so
  // crowded with look-alike soil) give a first solution from few tracks; its matches are few, so
  // pairs with fewer than min_pair_matches still count.
  const size_t coarse_tracks = std::max<size_t>(20, options.min_points() / 10);
  const Result<Solution> coarse = SolveOnce(problem, instants, CoarseOptions(options), options.match_window_px(), coarse_tracks);
  if (!coarse.ok()) return coarse;
  // Fine: matched again within a few pixels of where that solution puts them, most repeatable
  // keypoints find their partner.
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
