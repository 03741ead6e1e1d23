// Each stage of a tracker step alone (tracker_node/internal/kalman_stages.h).
#include "tracker_node/internal/kalman_stages.h"

#include <gtest/gtest.h>

#include <cmath>

namespace asparagus::tracker::internal {
namespace {

Hypothesis At(double x, double y, double length, double sigma = 0.001) {
  Hypothesis h;
  h.base_rig = {x, y};
  h.base_covariance_m2 = Eigen::Matrix2d::Identity() * sigma * sigma;
  h.stem_length_m = length;
  h.stem_length_variance_m2 = 4e-6;
  return h;
}

KalmanTrack TrackAt(double x, double y, double length, uint64_t id) {
  KalmanTrack t;
  t.id = id;
  t.x << x, y, length;
  t.P = Eigen::Vector3d(1e-6, 1e-6, 1e-5).asDiagonal();
  return t;
}

TEST(KalmanStagesTest, MeasurementsAreInTheFieldFrameAndABoundIsOnlyAFloor) {
  RigFrame frame;
  frame.R << 0, -1, 1, 0;  // the rig turned by 90 degrees
  frame.t_field = {10, 2};
  std::vector<Hypothesis> h = {At(0.1, 0.2, 0.22), At(0.3, 0.0, 0.18), At(0, 0, 0.2)};
  h[1].stem_length_is_lower_bound = true;
  h[2].score = 5;
  int rejected = 0;
  const std::vector<Measurement> m = Measure(h, frame, 1.0, &rejected);
  EXPECT_EQ(rejected, 1);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(m[0].z.x(), 10 - 0.2, 1e-12);
  EXPECT_NEAR(m[0].z.y(), 2 + 0.1, 1e-12);
  EXPECT_EQ(m[0].z.z(), 0.22);
  EXPECT_EQ(m[0].R(2, 2), 4e-6);
  EXPECT_EQ(m[0].height_floor_m, 0);
  EXPECT_EQ(m[1].height_floor_m, 0.18);
  EXPECT_EQ(m[1].R(2, 2), kUninformativeHeightVariance);
  EXPECT_TRUE(frame.ToRig(m[0].z.head<2>()).isApprox(Eigen::Vector2d(0.1, 0.2)));
}

TEST(KalmanStagesTest, PredictionGrowsEveryTrackByTheMotionAndProcessNoise) {
  std::vector<KalmanTrack> tracks = {TrackAt(0, 0, 0.2, 1)};
  Predict(Eigen::Matrix2d::Identity() * 4e-6, 1e-3, 2e-3, &tracks);
  EXPECT_NEAR(tracks[0].P(0, 0), 1e-6 + 4e-6 + 1e-6, 1e-15);
  EXPECT_NEAR(tracks[0].P(2, 2), 1e-5 + 4e-6, 1e-15);
  EXPECT_EQ(tracks[0].age, 1);
}

// Two spears 2 cm apart and two hypotheses: the global assignment gives each its own, though the
// first hypothesis is nearer to the second track than its own is (greedy would swap them).
TEST(KalmanStagesTest, AssociationIsGlobalAndGated) {
  std::vector<KalmanTrack> tracks = {TrackAt(0.000, 0, 0.2, 1), TrackAt(0.020, 0, 0.2, 2)};
  RigFrame frame;
  int rejected = 0;
  const std::vector<Measurement> m =
      Measure({At(0.0108, 0, 0.2, 0.004), At(0.0300, 0, 0.2, 0.004), At(0.5, 0, 0.2)}, frame, 1.0, &rejected);
  const Association a = Associate(tracks, m, 16.3, 40);
  ASSERT_EQ(a.measurement_of_track.size(), 2u);
  EXPECT_EQ(a.measurement_of_track[0], 0);
  EXPECT_EQ(a.measurement_of_track[1], 1);
  EXPECT_EQ(a.used, (std::vector<char>{1, 1, 0}));
  EXPECT_EQ(a.near_track, (std::vector<char>{1, 1, 0}));
}

TEST(KalmanStagesTest, UpdateFusesByTheCovariancesAndMissedTracksCount) {
  std::vector<KalmanTrack> tracks = {TrackAt(0, 0, 0.20, 1), TrackAt(1, 0, 0.20, 2)};
  tracks[1].missed = 2;
  Measurement m;
  m.z << 0.001, 0, 0.22;
  m.R = Eigen::Vector3d(1e-6, 1e-6, 1e-5).asDiagonal();  // as certain as the track: the mean
  Association a;
  a.measurement_of_track = {0, -1};
  Update({m}, a, &tracks);
  EXPECT_NEAR(tracks[0].x.x(), 0.0005, 1e-12);
  EXPECT_NEAR(tracks[0].x.z(), 0.21, 1e-12);
  EXPECT_NEAR(tracks[0].P(2, 2), 5e-6, 1e-15);
  EXPECT_EQ(tracks[0].associated, 2);
  EXPECT_EQ(tracks[1].missed, 3);
}

TEST(KalmanStagesTest, BirthsSkipHypothesesNearATrackOrPastTheDecisionLine) {
  std::vector<KalmanTrack> tracks;
  RigFrame frame;
  int rejected = 0;
  const std::vector<Measurement> m = Measure({At(0.2, 0, 0.2), At(-0.49, 0, 0.2), At(0.1, 0, 0.2)}, frame, 1.0, &rejected);
  Association a;
  a.used = {0, 0, 0};
  a.near_track = {0, 0, 1};
  uint64_t next_id = 7;
  EXPECT_EQ(Births(m, a, frame, -0.47, &next_id, &tracks), 1);
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 7u);
  EXPECT_EQ(next_id, 8u);
  EXPECT_NEAR(tracks[0].x.x(), 0.2, 1e-12);
}

TEST(KalmanStagesTest, TheReportCarriesEveryFieldOfEachTrack) {
  KalmanTrack t = TrackAt(5.2, 0.1, 0.23, 9);
  t.state = TrackState::kDecided;
  t.decision = Decision::kHarvest;
  t.associated = 11;
  t.missed = 1;
  RigFrame frame;
  frame.t_field = {5, 0};
  const std::vector<Track> r = Report({t}, frame);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].id, 9u);
  EXPECT_TRUE(r[0].base_rig.isApprox(Eigen::Vector2d(0.2, 0.1)));
  EXPECT_EQ(r[0].stem_length_m, 0.23);
  EXPECT_EQ(r[0].stem_length_variance_m2, 1e-5);
  EXPECT_EQ(r[0].associated_frames, 11);
  EXPECT_EQ(r[0].missed_frames, 1);
  EXPECT_EQ(r[0].decision, Decision::kHarvest);
}

}  // namespace
}  // namespace asparagus::tracker::internal
