// The solve's stages one by one (calib_node/internal/), each on inputs whose answer is known by
// construction: exact observations of known points from the sim rig's true poses, or the
// synthetic scenes of synthetic.h against their true geometry.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "calib_node/internal/bundle_adjustment.h"
#include "calib_node/internal/keypoints.h"
#include "calib_node/internal/matching.h"
#include "calib_node/internal/rig_frame.h"
#include "calib_node/internal/structure.h"
#include "calib_node/internal/tracks.h"
#include "calib_node/test/synthetic.h"
#include "common/rig.h"

namespace asparagus::calib::internal {
namespace {

constexpr double kDeg = M_PI / 180;
constexpr double kStepM = 0.3;  // rig travel between instants (1.5 m/s, 5 Hz)

// Known points seen exactly by the true sim rig over a few instants, the rig moving along x. The
// world is the rig at instant 0.
struct World {
  config::Rig rig = test::TrueRig();
  std::vector<Pose3> T_rig_cam;
  std::vector<double> focal;
  std::vector<Pose3> T_rig_world;  // per instant
  std::vector<Eigen::Vector3d> points;
  CameraFeatures some_features;  // what the images point at (only its presence matters)
};

World MakeWorld(int instants, double plane_slope = 0) {
  World w;
  for (const config::Camera& c : w.rig.camera()) {
    w.T_rig_cam.push_back(ToPose(c.t_rig_cam()));
    w.focal.push_back(FocalPx(ToCameraModel(c)));
  }
  for (int t = 0; t < instants; ++t) {
    Pose3 T = Pose3::Identity();
    T.translation().x() = -kStepM * t;
    w.T_rig_world.push_back(T);
  }
  for (double x = -0.5; x <= 0.5 + kStepM * instants; x += 0.05) {
    for (double y = -0.35; y <= 0.35; y += 0.05) w.points.emplace_back(x, y, plane_slope * x);
  }
  return w;
}

// Exact normalised observations of every point in view (|x|, |y| < 0.6) from every camera.
std::vector<Track> ExactTracks(const World& w) {
  std::vector<Track> tracks;
  for (const Eigen::Vector3d& p : w.points) {
    Track track;
    for (int t = 0; t < static_cast<int>(w.T_rig_world.size()); ++t) {
      for (int c = 0; c < static_cast<int>(w.T_rig_cam.size()); ++c) {
        const Eigen::Vector3d q = w.T_rig_cam[static_cast<size_t>(c)].inverse() * w.T_rig_world[static_cast<size_t>(t)] * p;
        const Eigen::Vector2d n = q.head<2>() / q.z();
        if (q.z() > 0 && n.cwiseAbs().maxCoeff() < 0.6) track.obs.push_back({t, c, n, true});
      }
    }
    if (track.obs.size() >= 2) tracks.push_back(track);
  }
  return tracks;
}

Images ImagesOf(const World& w) {
  Images images;
  images.at.assign(w.T_rig_world.size(), std::vector<Image>(w.T_rig_cam.size()));
  for (auto& row : images.at) {
    for (Image& im : row) im.features = &w.some_features;
  }
  return images;
}

Pose3 Displaced(const Pose3& T, double deg, const Eigen::Vector3d& shift_m) {
  Pose3 out = T;
  out.linear() = T.linear() * Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  out.translation() += shift_m;
  return out;
}

TEST(SolverStagesTest, OrbPixelUndoesThePyramidsRounding) {
  // Level 0 (31 px): as reported.
  EXPECT_EQ(OrbPixel({100.0f, 50.0f, 31, 0, 1}, 1024, 768), Eigen::Vector2d(100, 50));
  // Level 1 (31 x 1.2 px) of a 1024 x 768 image: the level image is 853 x 640 (round(size / 1.2)),
  // ORB reports its (100, 50) as (120, 60); pixel centres aligned, it lies at
  // (100.5 * 1024 / 853 - 0.5, 50.5 * 768 / 640 - 0.5) in the full image.
  const Eigen::Vector2d p = OrbPixel({120.0f, 60.0f, 31 * 1.2f, 0, 1}, 1024, 768);
  EXPECT_NEAR(p.x(), 100.5 * 1024 / 853 - 0.5, 1e-4);
  EXPECT_NEAR(p.y(), 50.5 * 768 / 640 - 0.5, 1e-4);
  // A size that is no level's: as reported.
  EXPECT_EQ(OrbPixel({120.0f, 60.0f, 33, 0, 1}, 1024, 768), Eigen::Vector2d(120, 60));
}

TEST(SolverStagesTest, GroundPointIsWhereTheRayMeetsTheGround) {
  // A camera 0.6 m up looking straight down, its x along the rig's x (so its y along -y).
  Pose3 T_rig_cam = Pose3::Identity();
  T_rig_cam.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_rig_cam.translation() << 0, 0, 0.6;
  const auto g = GroundPoint({0.1, 0.2}, T_rig_cam);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR((*g - Eigen::Vector3d(0.06, -0.12, 0)).norm(), 0, 1e-12);
  // Looking up, the ray never meets the ground.
  T_rig_cam.linear() = Eigen::Matrix3d::Identity();
  EXPECT_FALSE(GroundPoint({0.1, 0.2}, T_rig_cam).has_value());
}

TEST(SolverStagesTest, GroundShiftFindsTheRigsTravelBetweenInstants) {
  const config::Rig truth = test::TrueRig();
  const auto instants = test::MakeInstants(truth, {});
  const CameraModel model = ToCameraModel(truth.camera(1));
  const Pose3 T_rig_cam = ToPose(truth.camera(1).t_rig_cam());
  const CameraFeatures& a = instants[0].cameras[1];
  const CameraFeatures& b = instants[1].cameras[1];
  const auto shift = GroundShift(Normalise(a, model), Normalise(b, model), HammingDistances(a, b), T_rig_cam, T_rig_cam);
  ASSERT_TRUE(shift.has_value());
  // The rig moved 0.3 m along x, so the ground moved 0.3 m back under it; the scene's wobble and
  // heave move it by a few millimetres more.
  EXPECT_NEAR(shift->x(), -kStepM, 0.01);
  EXPECT_NEAR(shift->y(), 0, 0.01);
}

TEST(SolverStagesTest, MatchesAcrossCamerasMeetOnTheGround) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.spear_points = 0;  // every point on the ground
  const auto instants = test::MakeInstants(truth, scene);
  const config::CalibSolveOptions options = test::TestSolveOptions();
  const CameraFeatures& fa = instants[0].cameras[0];
  const CameraFeatures& fb = instants[0].cameras[1];
  const auto na = Normalise(fa, ToCameraModel(truth.camera(0)));
  const auto nb = Normalise(fb, ToCameraModel(truth.camera(1)));
  const Pose3 T_a = ToPose(truth.camera(0).t_rig_cam()), T_b = ToPose(truth.camera(1).t_rig_cam());
  const auto matches = MatchImages({&fa, &na, T_a}, {&fb, &nb, T_b}, true, 0.68 * 1024,
                                   options.match_window_px(), options);
  ASSERT_GE(matches.size(), options.min_pair_matches());
  // A right match is one ground point seen twice.
  int on_ground = 0;
  for (const auto& [i, j] : matches) {
    const auto ga = GroundPoint(na[static_cast<size_t>(i)], T_a);
    const auto gb = GroundPoint(nb[static_cast<size_t>(j)], T_b);
    if (ga && gb && (*ga - *gb).norm() < 0.005) ++on_ground;
  }
  EXPECT_GT(on_ground, 0.95 * static_cast<double>(matches.size())) << on_ground << " of " << matches.size();
}

TEST(SolverStagesTest, TracksJoinMatchedObservationsAndDropConflicts) {
  CameraFeatures f;
  Images images;
  images.at.assign(2, std::vector<Image>(1));
  for (int t = 0; t < 2; ++t) {
    Image& im = images.at[static_cast<size_t>(t)][0];
    im.features = &f;
    im.n = {{0.0 + t, 0.1}, {0.2 + t, 0.3}, {0.4 + t, 0.5}};
    im.first_id = 3 * t;
  }
  images.num_ids = 6;
  Disjoint sets(6);
  sets.Join(0, 3);  // a track over both instants
  sets.Join(1, 4);  // joined with two keypoints of instant 1's image: a conflict
  sets.Join(4, 5);
  // Keypoint 2 matched nothing: no track of one observation.
  const std::vector<Track> tracks = BuildTracks(images, sets);
  ASSERT_EQ(tracks.size(), 1u);
  ASSERT_EQ(tracks[0].obs.size(), 2u);
  EXPECT_EQ(tracks[0].obs[0].instant, 0);
  EXPECT_EQ(tracks[0].obs[0].n, Eigen::Vector2d(0.0, 0.1));
  EXPECT_EQ(tracks[0].obs[1].instant, 1);
  EXPECT_EQ(tracks[0].obs[1].n, Eigen::Vector2d(1.0, 0.1));
}

TEST(SolverStagesTest, TriangulationRecoversThePointAndRefusesWeakGeometry) {
  const World w = MakeWorld(1);
  const Eigen::Vector3d p(0.05, -0.02, 0.01);
  std::vector<Observation> obs;
  std::vector<Pose3> T_cam_world;
  for (int c : {0, 1}) {
    T_cam_world.push_back(w.T_rig_cam[static_cast<size_t>(c)].inverse());
    const Eigen::Vector3d q = T_cam_world.back() * p;
    obs.push_back({0, c, q.head<2>() / q.z(), true});
  }
  const auto got = Triangulate(obs, T_cam_world, {w.focal[0], w.focal[1]}, 1.0);
  ASSERT_TRUE(got.has_value());
  EXPECT_LT((*got - p).norm(), 1e-9);
  // One camera twice: no parallax.
  EXPECT_FALSE(Triangulate({obs[0], obs[0]}, {T_cam_world[0], T_cam_world[0]}, {w.focal[0], w.focal[0]}, 1.0));
  // One observation 4 px off its epipolar line, with a 1 px limit.
  const Pose3 T_1_0 = T_cam_world[1] * T_cam_world[0].inverse();
  const Eigen::Vector3d t = T_1_0.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Vector3d line = tx * T_1_0.linear() * obs[0].n.homogeneous();
  std::vector<Observation> off = obs;
  off[1].n += 4 / w.focal[1] * line.head<2>().normalized();
  EXPECT_FALSE(Triangulate(off, T_cam_world, {w.focal[0], w.focal[1]}, 1.0));
}

TEST(SolverStagesTest, InitialPosesByPnpAndByTheGroundShift) {
  World w = MakeWorld(3);
  // Soil relief of a few centimetres (EPnP wants points off one plane).
  for (Eigen::Vector3d& p : w.points) p.z() = 0.03 * std::sin(7 * p.x()) * std::cos(5 * p.y());
  std::vector<Track> tracks = ExactTracks(w);
  // Instant 2 has no observations: only the ground shift can pose it.
  for (Track& track : tracks) {
    std::vector<Observation> kept;
    for (const Observation& o : track.obs) {
      if (o.instant != 2) kept.push_back(o);
    }
    track.obs = kept;
  }
  MatchGraph graph(0);
  graph.shifts = {{}, {{-0.29, 0.001}, {-0.31, -0.001}, {-0.30, 0.0}}, {}};
  const Result<Poses> poses = InitialPoses(ImagesOf(w), w.T_rig_cam, w.focal, &graph, nullptr, &tracks);
  ASSERT_TRUE(poses.ok()) << poses.reason();
  EXPECT_EQ(poses.value().first, 0);
  ASSERT_TRUE(poses.value().Posed(1));
  const auto [dp, dr] = PoseDifference(*poses.value().T_rig_world[1], w.T_rig_world[1]);
  EXPECT_LT(dp, 1e-6);
  EXPECT_LT(dr, 1e-6);
  // Instant 2: instant 1's pose moved by the median shift, (-0.30, 0).
  ASSERT_TRUE(poses.value().Posed(2));
  const Eigen::Vector3d expected = poses.value().T_rig_world[1]->translation() + Eigen::Vector3d(-0.30, 0, 0);
  EXPECT_LT((poses.value().T_rig_world[2]->translation() - expected).norm(), 1e-12);
  // The tracks are triangulated where the points are: on the relief.
  int valid = 0;
  for (const Track& track : tracks) {
    if (!track.valid) continue;
    ++valid;
    const Eigen::Vector3d& p = track.p_world;
    EXPECT_NEAR(p.z(), 0.03 * std::sin(7 * p.x()) * std::cos(5 * p.y()), 1e-6);
  }
  EXPECT_GT(valid, 100);
}

TEST(SolverStagesTest, BundleAdjustmentCorrectsADisplacedCameraAndDropsAnOutlier) {
  const World w = MakeWorld(2);
  std::vector<Track> tracks = ExactTracks(w);
  // One observation of a track seen 6 times 20 px off.
  size_t outlier = 0;
  while (tracks[outlier].obs.size() < 6) ++outlier;
  Observation& off = tracks[outlier].obs[0];
  off.n.x() += 20 / w.focal[static_cast<size_t>(off.camera)];
  Poses start;
  for (size_t c = 0; c < w.T_rig_cam.size(); ++c) {
    const Pose3 T = c == 2 ? Displaced(w.T_rig_cam[c], 0.5, {0.004, -0.003, 0.002}) : w.T_rig_cam[c];
    start.T_cam_rig.push_back(T.inverse());
  }
  start.T_rig_world = {w.T_rig_world[0], w.T_rig_world[1]};
  start.first = 0;
  TriangulateTracks(start, w.focal, 60, &tracks);
  const Gauge gauge{{}, 0, 2, (w.T_rig_cam[0].translation() - w.T_rig_cam[2].translation()).norm()};
  const Result<Adjusted> adjusted =
      BundleAdjust(start, w.focal, gauge, {"cam0", "cam1", "cam2"}, test::TestSolveOptions(), &tracks);
  ASSERT_TRUE(adjusted.ok()) << adjusted.reason();
  for (size_t c = 0; c < 3; ++c) {
    const auto [dp, dr] = PoseDifference(adjusted.value().T_cam_rig[c].inverse(), w.T_rig_cam[c]);
    EXPECT_LT(dp, 1e-6) << c;
    EXPECT_LT(dr, 1e-6) << c;
  }
  EXPECT_FALSE(tracks[outlier].obs[0].kept);
  EXPECT_TRUE(tracks[outlier].obs[1].kept);
  EXPECT_TRUE(tracks[outlier].valid);
  const Reprojection r = MeasureReprojection(adjusted.value(), w.focal, tracks);
  EXPECT_LT(r.TotalRmsPx(), 1e-4);

  // A scale camera without points cannot carry the baseline.
  std::vector<Track> without_cam2;
  for (Track track : ExactTracks(w)) {
    std::vector<Observation> kept;
    for (const Observation& o : track.obs) {
      if (o.camera != 2) kept.push_back(o);
    }
    track.obs = kept;
    if (track.obs.size() >= 2) without_cam2.push_back(track);
  }
  TriangulateTracks(start, w.focal, 60, &without_cam2);
  const auto failed = BundleAdjust(start, w.focal, gauge, {"cam0", "cam1", "cam2"}, test::TestSolveOptions(), &without_cam2);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.reason(), "scale cameras cam0, cam2 are not both in the solve");
}

TEST(SolverStagesTest, InstantGroundsAreTheMeanOfEachInstantsPlane) {
  // Points on z = 0.02 + 0.01 x of the world, the rig at instant 1 moved 0.3 m along x: in that
  // instant's rig frame the plane is z = 0.023 + 0.01 x.
  World w = MakeWorld(2, 0.01);
  for (Eigen::Vector3d& p : w.points) p.z() += 0.02;
  Adjusted adjusted;
  adjusted.T_cam_rig = {w.T_rig_cam[0].inverse()};
  adjusted.T_rig_world = {w.T_rig_world[0], w.T_rig_world[1], std::nullopt};
  std::vector<Track> tracks;
  for (const Eigen::Vector3d& p : w.points) {
    Track track;
    track.p_world = p;
    track.valid = true;
    track.obs = {{0, 0, {0, 0}, true}, {1, 0, {0, 0}, true}};
    tracks.push_back(track);
  }
  const Result<InstantGrounds> g = FitInstantGrounds(adjusted, tracks, test::TestSolveOptions());
  ASSERT_TRUE(g.ok()) << g.reason();
  EXPECT_EQ(g.value().instants, (std::vector<int>{0, 1}));
  EXPECT_NEAR(g.value().plane.a, 0.01, 1e-9);
  EXPECT_NEAR(g.value().plane.b, 0, 1e-9);
  EXPECT_NEAR(g.value().plane.c, 0.0215, 1e-9);
  EXPECT_EQ(g.value().ground_points, static_cast<int>(w.points.size()));
  EXPECT_LT(g.value().plane_residual_mm, 1e-6);

  tracks.resize(test::TestSolveOptions().min_instant_ground_points() - 1);  // 19
  const Result<InstantGrounds> few = FitInstantGrounds(adjusted, tracks, test::TestSolveOptions());
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.reason(), "ground plane: only 19 triangulated points at the best-seen instant (need 20)");
}

TEST(SolverStagesTest, OutputFrameHasTheGroundAsZTheTravelAsXAndTheNominalCentroid) {
  // The solve's frame: the true rig frame turned by 20 deg of yaw and 2 deg of roll, so its
  // ground is tilted and the rig travels at -20 deg in it.
  const World w = MakeWorld(1);
  const Eigen::Matrix3d R_s_true = (Eigen::AngleAxisd(-20 * kDeg, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(2 * kDeg, Eigen::Vector3d::UnitX())).toRotationMatrix();
  Pose3 T_s_true = Pose3::Identity();
  T_s_true.linear() = R_s_true;
  T_s_true.translation() << 0.1, -0.05, 0.02;
  Adjusted adjusted;
  for (const Pose3& T : w.T_rig_cam) adjusted.T_cam_rig.push_back((T_s_true * T).inverse());
  // T_rig_world at instants 0 and 1, the world the solve frame at instant 0.
  Pose3 T_step = Pose3::Identity();
  T_step.translation().x() = -0.6;
  adjusted.T_rig_world = {Pose3::Identity(), T_s_true * T_step * T_s_true.inverse()};
  InstantGrounds grounds;
  grounds.instants = {0, 1};
  grounds.normal = R_s_true * Eigen::Vector3d::UnitZ();
  grounds.d = -grounds.normal.dot(T_s_true.translation());
  grounds.plane = {-grounds.normal.x() / grounds.normal.z(), -grounds.normal.y() / grounds.normal.z(),
                   -grounds.d / grounds.normal.z()};
  const Eigen::Vector2d centroid(0.01, -0.02);
  const OutputFrame frame = DeriveOutputFrame(adjusted, grounds, true, centroid, test::TestSolveOptions());
  EXPECT_NEAR(frame.travel_m, 0.6, 1e-12);
  // Back in the true rig frame, but for the centroid's in-ground shift.
  const Pose3 T_out_true = frame.T_out_s * T_s_true;
  EXPECT_LT((T_out_true.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(T_out_true.translation().z(), 0, 1e-9);
  Eigen::Vector2d got = Eigen::Vector2d::Zero();
  for (const Pose3& T : adjusted.T_cam_rig) got += (frame.T_out_s * T.inverse()).translation().head<2>();
  EXPECT_LT((got / 3 - centroid).norm(), 1e-12);
  // Some cameras held: the solve's frame stays.
  const OutputFrame held = DeriveOutputFrame(adjusted, grounds, false, centroid, test::TestSolveOptions());
  EXPECT_TRUE(held.T_out_s.isApprox(Pose3::Identity()));
}

}  // namespace
}  // namespace asparagus::calib::internal
