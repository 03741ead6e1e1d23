#include "fusion_node/tile_sync.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>

namespace asparagus::fusion {
namespace {

constexpr TimeNs kMs = 1'000'000;

class TileSyncTest : public ::testing::Test {
 protected:
  TileSyncTest() {
    options_.camera_ids = {"cam0", "cam1", "cam2"};
    options_.region.origin_x_m = -0.05;
    options_.region.origin_y_m = -0.04;
    options_.region.resolution_m_per_px = 0.001;
    options_.region.width_px = 100;
    options_.region.height_px = 80;
    options_.config.set_sync_wait_s(0.010);
    options_.config.set_max_pending_instants(3);
  }
  GroundTile Tile(const std::string& camera, TimeNs stamp) const {
    GroundTile t;
    t.camera_id = camera;
    t.trigger_stamp_ns = stamp;
    t.grid = options_.region;
    t.grid.origin_x_m += 0.01;  // a sub-rectangle on the lattice
    t.grid.width_px = 90;
    t.camera_position_rig = Eigen::Vector3d(0, -0.45, 0.6);
    t.probability = cv::Mat::zeros(t.grid.height_px, t.grid.width_px, CV_8UC1);
    return t;
  }
  SyncOptions options_;
};

TEST_F(TileSyncTest, CompleteInstantIsReadyOnItsLastTile) {
  TileSynchroniser sync(options_);
  EXPECT_TRUE(sync.Add(Tile("cam2", 100), 0).empty());
  EXPECT_TRUE(sync.Add(Tile("cam0", 100), 1).empty());
  const auto ready = sync.Add(Tile("cam1", 100), 2);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].stamp_ns, 100);
  ASSERT_EQ(ready[0].tiles.size(), 3u);
  EXPECT_EQ(ready[0].tiles[0].camera_id, "cam0");  // rig order
  EXPECT_EQ(ready[0].tiles[2].camera_id, "cam2");
  EXPECT_FALSE(ready[0].degraded());
  EXPECT_EQ(sync.counters().instants_complete, 1u);
  EXPECT_EQ(sync.pending(), 0u);
}

// A fusion_node restarted in lockstep after publishing instant 200 receives the trigger source's
// history (announcements of 100, 200, 300) and the camera writers' (their last two tiles: 200 and
// 300): it fuses 300 alone, complete, and counts the tiles of 200 as replayed.
TEST_F(TileSyncTest, ARestartedLockstepNodeSkipsTheInstantsItPublished) {
  options_.config.set_pacing(config::LOCKSTEP);
  auto replay = [&](TileSynchroniser& sync) {
    std::vector<Instant> out;
    auto take = [&](std::vector<Instant> ready) {
      for (Instant& i : ready) out.push_back(std::move(i));
    };
    for (TimeNs stamp : {100, 200, 300}) take(sync.Expect(stamp, options_.camera_ids));
    for (TimeNs stamp : {200, 300}) {
      for (const char* camera : {"cam2", "cam0", "cam1"}) take(sync.Add(Tile(camera, stamp), stamp));
    }
    return out;
  };
  TileSynchroniser restarted(options_);
  restarted.SkipThrough(200);
  const std::vector<Instant> ready = replay(restarted);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].stamp_ns, 300);
  EXPECT_EQ(ready[0].tiles.size(), 3u);
  EXPECT_FALSE(ready[0].degraded());
  EXPECT_EQ(restarted.counters().replayed, 3u);
  EXPECT_EQ(restarted.counters().dropped(), 0u);
  EXPECT_EQ(restarted.pending(), 0u);
  // The guard: without SkipThrough, instant 200 goes out again and 100 waits for tiles that never come.
  TileSynchroniser afresh(options_);
  const std::vector<Instant> again = replay(afresh);
  ASSERT_FALSE(again.empty());
  EXPECT_NE(again.front().stamp_ns, 300);
}

TEST_F(TileSyncTest, MissingCameraIsFusedDegradedAfterTheWait) {
  TileSynchroniser sync(options_);
  sync.Add(Tile("cam0", 100), 50 * kMs);
  sync.Add(Tile("cam2", 100), 51 * kMs);
  EXPECT_EQ(sync.NextPoll(), 60 * kMs);
  EXPECT_TRUE(sync.Poll(59 * kMs).empty());
  const auto ready = sync.Poll(60 * kMs);  // first arrival + 10 ms
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].missing_cameras, std::vector<std::string>{"cam1"});
  EXPECT_EQ(ready[0].tiles.size(), 2u);
  EXPECT_EQ(sync.counters().instants_degraded, 1u);
  EXPECT_FALSE(sync.NextPoll());
  // Its straggler is late.
  EXPECT_TRUE(sync.Add(Tile("cam1", 100), 61 * kMs).empty());
  EXPECT_EQ(sync.counters().late, 1u);
}

TEST_F(TileSyncTest, ACompleteNewerInstantFlushesOlderIncompleteOnes) {
  TileSynchroniser sync(options_);
  sync.Add(Tile("cam0", 100), 0);
  sync.Add(Tile("cam1", 100), 0);
  sync.Add(Tile("cam0", 200), 1);
  sync.Add(Tile("cam1", 200), 1);
  const auto ready = sync.Add(Tile("cam2", 200), 2);
  ASSERT_EQ(ready.size(), 2u);
  EXPECT_EQ(ready[0].stamp_ns, 100);
  EXPECT_TRUE(ready[0].degraded());
  EXPECT_EQ(ready[1].stamp_ns, 200);
  EXPECT_FALSE(ready[1].degraded());
}

TEST_F(TileSyncTest, TooManyPendingInstantsFuseTheOldest) {
  TileSynchroniser sync(options_);
  sync.Add(Tile("cam0", 100), 0);
  sync.Add(Tile("cam0", 200), 0);
  sync.Add(Tile("cam0", 300), 0);
  const auto ready = sync.Add(Tile("cam0", 400), 0);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].stamp_ns, 100);
  EXPECT_EQ(sync.pending(), 3u);
}

TEST_F(TileSyncTest, DuplicateAndOutOfOrderTilesAreDropped) {
  TileSynchroniser sync(options_);
  sync.Add(Tile("cam0", 200), 0);
  sync.Add(Tile("cam0", 200), 0);
  EXPECT_EQ(sync.counters().duplicate, 1u);
  sync.Add(Tile("cam0", 100), 0);
  EXPECT_EQ(sync.counters().out_of_order, 1u);
  EXPECT_EQ(sync.counters().accepted, 1u);
  EXPECT_EQ(sync.counters().dropped(), 2u);
}

TEST_F(TileSyncTest, MalformedTilesAreDroppedAndCounted) {
  TileSynchroniser sync(options_);
  GroundTile t = Tile("camX", 100);
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().unknown_camera, 1u);

  t = Tile("cam0", 100);
  t.probability = cv::Mat::zeros(80, 89, CV_8UC1);
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().wrong_size, 1u);
  EXPECT_NE(sync.last_problem().find("cam0"), std::string::npos);

  // A message whose data is one byte short (FromMsg makes it a 1 x length image).
  t = Tile("cam0", 100);
  t.probability = cv::Mat::zeros(1, 90 * 80 - 1, CV_8UC1);
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().wrong_size, 2u);

  t = Tile("cam0", 100);
  t.probability = cv::Mat::zeros(80, 90, CV_16UC1);
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().wrong_size, 3u);

  t = Tile("cam0", 100);
  t.footprint.spans = {{0, 0, 90}, {1, 0, 91}};  // past the tile's width
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().wrong_size, 4u);
  EXPECT_NE(sync.last_problem().find("footprint span 1 (row 1, pixels 0..91) is empty or outside the 90x80 tile"),
            std::string::npos)
      << sync.last_problem();
  t.footprint.spans = {{0, 0, 50}, {0, 40, 90}};
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().wrong_size, 5u);
  EXPECT_NE(sync.last_problem().find("span 1 (row 0, pixels 40..90) is out of order or overlaps"), std::string::npos)
      << sync.last_problem();

  t = Tile("cam0", 100);
  t.camera_position_rig.x() = std::numeric_limits<double>::quiet_NaN();
  sync.Add(t, 0);
  t = Tile("cam0", 100);
  t.grid.origin_x_m = std::numeric_limits<double>::infinity();
  sync.Add(t, 0);
  t = Tile("cam0", 100);
  t.grid.origin_x_m += 0.0005;  // half a pixel off the lattice
  sync.Add(t, 0);
  t = Tile("cam0", 100);
  t.grid.origin_x_m += 0.02;  // sticks out of the region
  sync.Add(t, 0);
  t = Tile("cam0", 100);
  t.camera_position_rig.z() = -0.1;
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().bad_geometry, 5u);

  t = Tile("cam0", 100);
  t.calibration_version = 3;
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().unknown_calibration, 1u);
  sync.AcceptCalibrationVersion("cam0", 3);
  sync.Add(t, 0);
  EXPECT_EQ(sync.counters().accepted, 1u);
  EXPECT_EQ(sync.counters().dropped(), 12u);
  EXPECT_EQ(sync.pending(), 1u);
}

// Instants stamped 1000, 1001, ... 100 ms apart; cam0's tile first, cam1's `cam1_delay` later,
// cam2's `cam2_delay` later. The synchroniser is polled before each tile, as the node does.
void Feed(TileSynchroniser& sync, const std::function<GroundTile(const std::string&, TimeNs)>& tile, int instants,
          TimeNs cam1_delay, TimeNs cam2_delay, TimeNs* now, TimeNs* stamp) {
  for (int i = 0; i < instants; ++i, *now += 100 * kMs, ++*stamp) {
    for (const auto& [camera, delay] : {std::pair{"cam0", TimeNs{0}}, {"cam1", cam1_delay}, {"cam2", cam2_delay}}) {
      sync.Poll(*now + delay);
      sync.Add(tile(camera, *stamp), *now + delay);
    }
    sync.Poll(*now + 99 * kMs);
  }
}

// Issue 34: the wait follows the tiles' spread: with tiles 1-3 ms after the first, a lost tile
// holds its instant 3 ms + the margin, not the 10 ms bound; when tiles come 30 ms apart, the wait
// grows to the bound, counting the tiles that came after their instant went on.
config::SyncWaitAdaptation Adaptation(double min_s, double margin_s, double quantile, uint32_t window_tiles) {
  config::SyncWaitAdaptation a;
  a.set_min_s(min_s);
  a.set_margin_s(margin_s);
  a.set_quantile(quantile);
  a.set_window_tiles(window_tiles);
  return a;
}

TEST_F(TileSyncTest, TheWaitFollowsTheTilesArrivalSpreadWithinItsBounds) {
  *options_.config.mutable_adaptive_wait() = Adaptation(0.002, 0.001, 1.0, 8);
  TileSynchroniser sync(options_);
  const auto tile = [this](const std::string& c, TimeNs s) { return Tile(c, s); };
  TimeNs now = 0, stamp = 1000;
  EXPECT_EQ(sync.wait_ns(), 10 * kMs);
  Feed(sync, tile, 3, 1 * kMs, 3 * kMs, &now, &stamp);  // 6 delays: the window is not full
  EXPECT_EQ(sync.wait_ns(), 10 * kMs);
  Feed(sync, tile, 1, 1 * kMs, 3 * kMs, &now, &stamp);
  EXPECT_EQ(sync.wait_ns(), 4 * kMs);  // the largest delay, 3 ms, + 1 ms
  // cam2's tile is lost: the instant goes on 4 ms after cam0's tile.
  sync.Add(Tile("cam0", stamp), now);
  sync.Add(Tile("cam1", stamp), now + 1 * kMs);
  EXPECT_EQ(sync.NextPoll(), now + 4 * kMs);  // at the adapted wait
  EXPECT_TRUE(sync.Poll(now + 4 * kMs - 1).empty());
  ASSERT_EQ(sync.Poll(now + 4 * kMs).size(), 1u);
  now += 100 * kMs, ++stamp;
  // Tiles close together: the bound below.
  Feed(sync, tile, 4, 0, 0, &now, &stamp);
  EXPECT_EQ(sync.wait_ns(), 2 * kMs);
  // cam2 now comes 30 ms late, after its instant went on: its delays count, and the wait grows
  // to the 10 ms bound.
  Feed(sync, tile, 4, 0, 30 * kMs, &now, &stamp);
  EXPECT_EQ(sync.counters().late, 4u);
  EXPECT_EQ(sync.wait_ns(), 10 * kMs);
}

TEST_F(TileSyncTest, TheWaitsQuantileLeavesTheRareStragglerOut) {
  options_.config.set_sync_wait_s(0.050);
  *options_.config.mutable_adaptive_wait() = Adaptation(0.002, 0, 0.9, 20);
  TileSynchroniser sync(options_);
  const auto tile = [this](const std::string& c, TimeNs s) { return Tile(c, s); };
  TimeNs now = 0, stamp = 1000;
  Feed(sync, tile, 9, 5 * kMs, 5 * kMs, &now, &stamp);
  Feed(sync, tile, 1, 5 * kMs, 40 * kMs, &now, &stamp);  // one straggler in 20 delays
  EXPECT_EQ(sync.wait_ns(), 5 * kMs);                     // the 18th of 20
}

// Lockstep has no wait to adapt; the fixed wait stays when no adaptation is configured.
TEST_F(TileSyncTest, TheWaitStaysWithoutAdaptation) {
  TileSynchroniser sync(options_);
  const auto tile = [this](const std::string& c, TimeNs s) { return Tile(c, s); };
  TimeNs now = 0, stamp = 1000;
  Feed(sync, tile, 20, 0, 0, &now, &stamp);
  EXPECT_EQ(sync.wait_ns(), 10 * kMs);
}

TEST_F(TileSyncTest, RejectsUnusableOptions) {
  SyncOptions o = options_;
  o.camera_ids = {"a", "a"};
  EXPECT_THROW(TileSynchroniser{o}, std::invalid_argument);
  o = options_;
  o.config.set_sync_wait_s(0);
  EXPECT_THROW(TileSynchroniser{o}, std::invalid_argument);
  o = options_;
  o.config.set_max_pending_instants(0);
  try {
    TileSynchroniser sync(o);
    ADD_FAILURE() << "accepted max_pending_instants 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SyncOptions: max_pending_instants: must be >= 1, got 0\n");
  }
  o = options_;
  o.camera_ids.clear();
  EXPECT_THROW(TileSynchroniser{o}, std::invalid_argument);
  const std::pair<config::SyncWaitAdaptation, std::string> unusable[] = {
      {Adaptation(0, 0, 1.0, 8), "min_s: must be > 0, got 0"},
      {Adaptation(0.011, 0, 1.0, 8), "adaptive_wait.min_s must not exceed sync_wait_s, its bound"},
      {Adaptation(0.001, -1, 1.0, 8), "margin_s: must be >= 0, got -1"},
      {Adaptation(0.001, 0, 0.0, 8), "quantile: must be > 0, got 0"},
      {Adaptation(0.001, 0, 1.5, 8), "quantile: must be <= 1, got 1.5"},
      {Adaptation(0.001, 0, 1.0, 0), "window_tiles: must be >= 1, got 0"},
      {config::SyncWaitAdaptation(), "min_s: must be > 0, got 0"}};  // unset: 0, as no default is stated
  for (const auto& [a, problem] : unusable) {
    o = options_;
    *o.config.mutable_adaptive_wait() = a;
    try {
      TileSynchroniser sync(o);
      ADD_FAILURE() << "accepted " << a.ShortDebugString();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(problem), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace asparagus::fusion
