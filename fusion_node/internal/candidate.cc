#include "fusion_node/internal/candidate.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "fusion_node/hypotheses.h"
#include "fusion_node/internal/arm_fit.h"
#include "fusion_node/internal/lines.h"
#include "fusion_node/internal/window.h"

namespace asparagus::fusion::internal {

bool PlaceBase(const Scene& s, const ArmSet& set, BaseFit* fit) {
  const std::vector<Arm>& arms = s.arms;
  const int k_own = set.own();
  // A triangle may have one pair of lines that do not cross (two cameras facing each other
  // across the spear see its arms on one line); the third crosses both.
  for (int i = 0; i < k_own; ++i) {
    for (int j = i + 1; j < k_own; ++j) {
      Eigen::Vector2d x;
      if (Intersect(arms[set.arms[i]], arms[set.arms[j]], s.min_sin, &x)) fit->corners.push_back(x);
    }
  }
  if (static_cast<int>(fit->corners.size()) < (k_own == 3 ? 2 : 1)) return false;
  Eigen::Vector2d mu = Eigen::Vector2d::Zero();
  for (const auto& c : fit->corners) mu += c;
  mu /= static_cast<double>(fit->corners.size());  // eq. 1 for a triangle
  fit->corner_mean = mu;
  // The base where the lines meet best, each weighted by its perpendicular variance there: a
  // short arm's direction is far less certain than a long one's, and eq. 1 weighs them alike.
  for (int iteration = 0; iteration < 2; ++iteration) {
    Eigen::Matrix2d a_sum = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b_sum = Eigen::Vector2d::Zero();
    for (int i = 0; i < k_own; ++i) {
      const Arm& a = arms[set.arms[i]];
      const Eigen::Vector2d normal(-a.axis.y(), a.axis.x());
      const Eigen::Matrix2d nn = normal * normal.transpose() / LineVariance(a, mu, s.o);
      a_sum += nn;
      b_sum += nn * a.centroid_m;
    }
    mu = a_sum.ldlt().solve(b_sum);
  }
  fit->base = mu;
  // Lines that do not meet within their variances (one arm merged with another spear's) pull
  // the base off: such a triangle ranks as a pair, so that the pair of its two good arms wins
  // when there is one; it stays a candidate, so its arms form no ghost elsewhere.
  // k lines meeting at a fitted point leave k - 2 degrees of freedom: the bound per degree.
  if (k_own >= 3) {
    double chi2 = 0;
    for (int i = 0; i < k_own; ++i) chi2 += LineChi2(arms[set.arms[i]], mu, s.o);
    fit->spread = chi2 > s.o.max_line_chi2() * (k_own - 2);
  }
  return true;
}

bool MeasureArms(const Scene& s, const ArmSet& set, const Eigen::Vector2d& mu, ArmsAtBase* m) {
  const std::vector<Arm>& arms = s.arms;
  const config::FusionHypotheses& o = s.o;
  const int k = static_cast<int>(set.arms.size()), k_own = set.own();
  // S and t weigh the size of the spear's own arms. A blob refit to its near part (end_merged)
  // is the nearer spear's arm, but its area and length are also the farther object's: beside an
  // arm that is not end-merged, its size is not weighed (in S, t, the mean length that makes a
  // pair oversize, and the S that scales the Steiner ellipse). The rank's S term keeps every own
  // arm's, so such a pair does not outrank one without (lab seed 3's clump at 2048x1536 swapped
  // its pairs so). `oversize` still asks every own arm to be large: a merged blob is.
  int whole = 0;  // own arms not end-merged
  for (int i = 0; i < k_own; ++i) whole += !arms[set.arms[i]].end_merged;
  const bool skip_merged_size = whole > 0;
  m->sized = skip_merged_size ? whole : k_own;
  m->lengths.assign(k, 0);
  for (int i = 0; i < k; ++i) {
    const Arm& a = arms[set.arms[i]];
    if (i < k_own ? !OnArm(a, mu, o) : !InsideArm(a, mu, o)) return false;
    const double along = (mu - a.centroid_m).dot(a.axis);
    m->lengths[i] = a.far_m - along;
    // The paper's "mean on a blob": spear cells at the base, or (an unmarked stem foot) along
    // the arm's line within the hidden length after it.
    if (!m->on_blob) {
      const GroundTile& tile = s.instant.tiles[a.camera];
      const double step = tile.grid.resolution_m_per_px;
      const double reach = o.base_before_near_m() + HiddenBase(a, mu, o);
      for (double u = 0; u <= reach + 0.5 * step && !m->on_blob; u += step)
        m->on_blob = OnBlob(tile, mu + u * a.axis, tile.working_threshold);
    }
    // A merged blob's line is a compromise of two arms: it confirms the base, not places it.
    if (i >= k_own) continue;
    const Eigen::Vector2d normal(-a.axis.y(), a.axis.x());
    m->info += normal * normal.transpose() / LineVariance(a, mu, o);
    m->rank_score += a.score;
    if (skip_merged_size && a.end_merged) continue;
    m->score += a.score;
    m->mean_length += m->lengths[i];
  }
  m->score /= m->sized;
  m->rank_score /= k_own;
  m->mean_length /= m->sized;
  return true;
}

// S and t are priors on a typical arm's size. Spears over ~30 cm fail them by being large
// (arms 0.4-0.65 m): arms that meet (three lines within max_line_chi2, or two whose far-end
// rays meet, below), each larger than typical, need neither; with whole arms near the
// region's edge (tile_margin_m) a 27 cm spear's pair is already that large. Short arms (a
// weed, a spear cut off at the edge of sight) still face both.
bool SkipsSizePriors(const Scene& s, const ArmSet& set, const BaseFit& fit, const ArmsAtBase& m) {
  const std::vector<Arm>& arms = s.arms;
  const config::FusionHypotheses& o = s.o;
  const int k_own = set.own();
  bool oversize = !fit.spread && m.mean_length > o.arm_length_mean_m();
  for (int i = 0; i < k_own && oversize; ++i) {
    const Arm& a = arms[set.arms[i]];
    oversize = a.eccentricity + a.area_m2 / o.typical_arm_area_m2() > 2.0;
  }
  if (!oversize || k_own != 2) return oversize;
  // Two lines always cross; two rays in space seldom meet. A pair skips the priors only when
  // the rays through its arms' far ends meet at one apex (two spears' arms merged in a clump
  // make large blobs too, whose rays miss), or, when both arms run out of sight so that no
  // apex shows, when both are solid (a merged blob is less solid than low_solidity): a tall
  // spear near the edge of sight. Or when its merged third line passes through the crossing
  // within its variance, as a triangle's lines meet, and that blob is solid: two arms end to
  // end on one ray, not side by side. A blob refit to its near part has the nearer spear's
  // line; that the crossing lies on the blob (InsideArm, above) is then what it confirms.
  if (set.merged) {
    const Arm& merged = arms[set.arms[2]];
    return merged.solidity >= o.low_solidity() &&
           (merged.end_merged || LineChi2(merged, fit.base, o) <= o.max_line_chi2());
  }
  const Arm& a = arms[set.arms[0]];
  const Arm& b = arms[set.arms[1]];
  // A window line has no far end of its own, so no ray checks the arm's: no exemption.
  return a.window || b.window                ? false
         : a.truncated && b.truncated ? std::min(a.solidity, b.solidity) >= o.low_solidity()
                                      : FarRaysMeet(a, b, o.max_apex_ray_distance_m());
}

bool PassesGates(const Scene& s, const ArmSet& set, const BaseFit& fit, const ArmsAtBase& m, double* t) {
  const std::vector<Arm>& arms = s.arms;
  const config::FusionHypotheses& o = s.o;
  const int k = static_cast<int>(set.arms.size()), k_own = set.own();
  if (o.max_near_end_misfit_m() > 0 && k_own >= 2 &&
      NearEndMisfit(arms, set.arms, k_own, fit.base, o) > o.max_near_end_misfit_m())
    return false;
  const bool oversize = SkipsSizePriors(s, set, fit, m);
  // Two lines always cross somewhere: with every camera there and no third line confirming
  // the crossing, both blobs must look like a spear's arm (weed tufts pass S; their blobs are
  // less solid). With a camera missing, pairs are the rule and keep the arm gates only.
  if (k == 2 && !s.degraded && std::min(arms[set.arms[0]].solidity, arms[set.arms[1]].solidity) < o.min_pair_solidity())
    return false;
  if (!m.on_blob || (m.score >= o.max_score() && !oversize)) return false;
  // One spear's arms all follow its height, so more than a triangle's three (a grown triangle)
  // make its mean length no more certain: a grown set is held to its triangle's t.
  const int independent = std::min(m.sized, 3);
  *t = std::abs(m.mean_length - o.arm_length_mean_m()) / (o.arm_length_sigma_m() / std::sqrt(independent));
  return !(*t >= o.max_length_t() && !oversize);
}

Eigen::Matrix2d BaseCovariance(const BaseFit& fit, const ArmsAtBase& m) {
  Eigen::Matrix2d cov = m.info.inverse();
  if (fit.corners.size() >= 3) {
    // Paper eq. 2 in SI units: the Steiner circumellipse (whose matrix is 2/3 of the corners'
    // scatter about the centroid, semi-axes squared as eigenvalues) scaled by the mean score.
    // (Two corners, two lines on one: no triangle, the lines' covariance alone.)
    Eigen::Matrix2d steiner = Eigen::Matrix2d::Zero();
    for (const auto& c : fit.corners) steiner += (c - fit.corner_mean) * (c - fit.corner_mean).transpose();
    cov += m.score * (2.0 / 3.0) * steiner;
  }
  return cov;
}

// Similar triangles per camera, combined by inverse variance; the spread between cameras
// inflates the variance when it exceeds what the length error explains (Birge ratio). Arms
// cut off by the edge of sight only give a lower bound: they count only when all are cut.
Rays MeasureHeight(const Scene& s, const ArmSet& set, const Eigen::Vector2d& mu, const std::vector<double>& lengths,
                   Hypothesis* h) {
  const std::vector<Arm>& arms = s.arms;
  const config::FusionHypotheses& o = s.o;
  const int k_own = set.own();
  Rays r;
  for (int i = 0; i < k_own; ++i) {
    r.all_cut = r.all_cut && arms[set.arms[i]].truncated;
    r.any_clean = r.any_clean || (!arms[set.arms[i]].truncated && !arms[set.arms[i]].end_merged);
  }
  for (int i = 0; i < k_own; ++i) {
    const Arm& a = arms[set.arms[i]];
    if (a.truncated && !r.all_cut) continue;
    if (a.window) continue;  // a window line has no far end
    // A blob merged end to end reaches past this spear's apex (to the farther object's end).
    if (a.end_merged && r.any_clean) continue;
    const Eigen::Vector3d& cam = s.instant.tiles[a.camera].camera_position_rig;
    const double d = (mu - cam.head<2>()).norm();
    const double l = std::max(lengths[i], 0.0);
    const double z = cam.z();
    r.heights.push_back(HeightFromArm(l, d, z));
    const double dh = z * d / ((d + l) * (d + l)) * o.arm_length_error_m();
    r.weights.push_back(1.0 / (dh * dh));
    const Eigen::Vector2d far = a.centroid_m + a.far_m * a.axis;
    const Eigen::Vector3d dir = (Eigen::Vector3d(far.x(), far.y(), 0) - cam).normalized();
    r.projections.push_back(Eigen::Matrix3d::Identity() - dir * dir.transpose());
    r.cameras.push_back(cam);
    r.directions.push_back(dir);
  }
  // An arm merged with a farther spear's on the same ray only gets longer, and its ray then
  // misses the apex the others meet at: drop the tallest estimate until the rays agree.
  r.keep.resize(r.heights.size());
  for (size_t i = 0; i < r.heights.size(); ++i) r.keep[i] = static_cast<int>(i);
  auto triangulate = [&]() {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (int i : r.keep) {
      A += r.projections[i];
      rhs += r.projections[i] * r.cameras[i];
    }
    return Eigen::Vector3d(A.ldlt().solve(rhs));
  };
  // Rays at a small angle meet anywhere along a long stretch (two cameras at one place: along
  // the whole ray), which the least squares turns into an apex far off the spear.
  const double min_sin = std::sin(o.min_crossing_angle_rad());
  auto place_apex = [&]() {
    for (size_t i = 0; i < r.keep.size(); ++i)
      for (size_t j = i + 1; j < r.keep.size(); ++j)
        if (r.directions[r.keep[i]].cross(r.directions[r.keep[j]]).norm() >= min_sin) return true;
    return false;
  };
  while (r.keep.size() >= 2) {
    r.apex = place_apex();
    if (!r.apex) break;
    h->tip_rig = triangulate();
    double worst = 0;
    for (int i : r.keep) worst = std::max(worst, (r.projections[i] * (h->tip_rig - r.cameras[i])).norm());
    if (worst <= o.max_apex_ray_distance_m()) break;
    r.keep.erase(std::max_element(r.keep.begin(), r.keep.end(),
                                  [&](int x, int y) { return r.heights[x] < r.heights[y]; }));
  }
  double sw = 0, swh = 0;
  for (int i : r.keep) {
    sw += r.weights[i];
    swh += r.weights[i] * r.heights[i];
  }
  h->height_m = swh / sw;
  double chi2 = 0;
  for (int i : r.keep) chi2 += r.weights[i] * (r.heights[i] - h->height_m) * (r.heights[i] - h->height_m);
  const int kh = static_cast<int>(r.keep.size());
  h->height_variance_m2 = (1.0 / sw) * std::max(1.0, kh > 1 ? chi2 / (kh - 1) : 1.0);
  // A lower bound only: flagged, and with a variance as large as the height itself.
  h->stem_length_is_lower_bound = r.all_cut;
  return r;
}

// The window line's cells along its ray run at least to the tip of the arm's spear (further
// when merged there).
bool WindowLinesReachTip(const Scene& s, const ArmSet& set, const Eigen::Vector2d& mu, double height_m) {
  const config::FusionHypotheses& o = s.o;
  for (int i : set.arms) {
    const Arm& line = s.arms[i];
    if (!line.window || o.window_min_height_ratio() <= 0) continue;
    const GroundTile& tile = s.instant.tiles[line.camera];
    const double l = WindowExtent(tile, o, line);  // from the line's near end, the base
    const Eigen::Vector2d beyond = line.centroid_m + (line.near_m + l + 2 * tile.grid.resolution_m_per_px) * line.axis;
    if (l < 0 || !s.seen.at(tile.camera_id).SeenAround(tile.grid, beyond)) continue;  // out of sight: no bound
    const double d = (mu - tile.camera_position_rig.head<2>()).norm(), z = tile.camera_position_rig.z();
    if (HeightFromArm(l, d, z) < o.window_min_height_ratio() * height_m) return false;
  }
  return true;
}

bool MeasureStem(const Scene& s, const Rays& r, const Eigen::Matrix2d& cov, bool bound, bool all_cut, Hypothesis* h) {
  const config::FusionHypotheses& o = s.o;
  const Eigen::Vector2d mu = h->base_rig;
  const Eigen::Vector3d base3(mu.x(), mu.y(), 0);
  double stem_variance = h->height_variance_m2;
  const int kh = static_cast<int>(r.keep.size());
  if (kh >= 2 && r.apex) {
    // The apex's covariance from its rays: a far end off by the length error moves its ray, at
    // the apex's height, by that error times (z - h) / z. Per-camera similar triangles disagree
    // on a leaning spear however well its rays meet, so their spread does not enter here.
    Eigen::Matrix3d ray_info = Eigen::Matrix3d::Zero();
    double chi2_rays = 0;
    for (int i : r.keep) {
      const double z = r.cameras[i].z();
      const double sigma = o.arm_length_error_m() * std::max(0.1, (z - h->tip_rig.z()) / z);
      ray_info += r.projections[i] / (sigma * sigma);
      chi2_rays += (r.projections[i] * (h->tip_rig - r.cameras[i])).squaredNorm() / (sigma * sigma);
    }
    const int dof = 2 * kh - 3;
    const Eigen::Matrix3d tip_cov = ray_info.inverse() * std::max(1.0, chi2_rays / dof);
    const Eigen::Vector3d stem = h->tip_rig - base3;
    const Eigen::Vector3d u = stem.norm() > 1e-6 ? Eigen::Vector3d(stem.normalized()) : Eigen::Vector3d::UnitZ();
    const double v = u.dot(tip_cov * u) + u.head<2>().dot(cov * u.head<2>());
    // Rays too close to parallel to place the apex: the similar triangles' variance stands.
    if (std::isfinite(v) && v > 0) stem_variance = v;
  } else {
    // One ray (or rays from one place): the apex straight above the base, at the
    // similar-triangles height; a lean along the ray, which it cannot see, changes that height
    // by about h lean (z - h) / d.
    h->tip_rig = Eigen::Vector3d(mu.x(), mu.y(), h->height_m);
    const Eigen::Vector3d& cam = r.cameras[r.keep[0]];  // the camera the height came from
    const double d = std::max((mu - cam.head<2>()).norm(), 0.05);
    const double lean = h->height_m * o.stem_lean_sigma_rad() * std::max(0.0, cam.z() - h->height_m) / d;
    stem_variance += lean * lean;
  }
  h->stem_length_m = (h->tip_rig - base3).norm();
  if (!all_cut && h->height_m < o.min_height_m()) return false;
  h->stem_length_variance_m2 = stem_variance;
  if (bound) h->stem_length_variance_m2 = std::max(h->stem_length_variance_m2, h->stem_length_m * h->stem_length_m);
  return true;
}

// S over max_score only says the arms are large, which SkipsSizePriors accepted: uncapped, a
// blob's halves (smaller, so smaller S) outranked its whole by more than their looser base cost.
double Rank(const config::FusionHypotheses& o, const ArmSet& set, bool spread, bool window, double max_var,
            double rank_score) {
  return -1000.0 * (set.own() - (spread ? 1.5 : 0.0) + (set.merged ? 0.5 : 0.0) - (window ? 0.7 : 0.0)) +
         std::sqrt(max_var) / o.max_base_sigma_m() + std::min(rank_score, o.max_score());
}

bool Evaluate(const Scene& s, const ArmSet& set, Candidate* out) {
  const config::FusionHypotheses& o = s.o;
  BaseFit fit;
  if (!PlaceBase(s, set, &fit)) return false;
  ArmsAtBase m;
  if (!MeasureArms(s, set, fit.base, &m)) return false;
  double t = 0;
  if (!PassesGates(s, set, fit, m, &t)) return false;
  const Eigen::Matrix2d cov = BaseCovariance(fit, m);
  const double max_var = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(1);
  if (!(max_var < o.max_base_sigma_m() * o.max_base_sigma_m())) return false;

  Hypothesis& h = out->h;
  h.base_rig = fit.base;
  h.base_covariance_m2 = cov;
  h.score = m.score;
  h.length_t = t;
  const Rays rays = MeasureHeight(s, set, fit.base, m.lengths, &h);
  // Every whole arm merged end to end with a farther object's: each reaches past the apex, so
  // the height is at most an upper bound, held as loosely as a lower bound.
  // A window line's pair has one far end, the arm's, which no other ray checks (it may run on
  // into a farther object's): its height is held as loosely as a bound too.
  const bool window = std::any_of(set.arms.begin(), set.arms.end(), [&](int i) { return s.arms[i].window; });
  if (!WindowLinesReachTip(s, set, fit.base, h.height_m)) return false;
  const bool bound = !rays.any_clean || window;  // (every arm cut off is such a bound too)
  if (bound) h.height_variance_m2 = std::max(h.height_variance_m2, h.height_m * h.height_m);
  if (!MeasureStem(s, rays, cov, bound, rays.all_cut, &h)) return false;
  h.arms = set.arms;
  for (int a : set.arms) h.camera_ids.push_back(s.instant.tiles[s.arms[a].camera].camera_id);
  out->set = set;
  out->spread = fit.spread;
  out->rank = Rank(o, set, fit.spread, window, max_var, m.rank_score);
  return true;
}

}  // namespace asparagus::fusion::internal
