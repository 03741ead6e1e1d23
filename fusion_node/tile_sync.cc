#include "fusion_node/tile_sync.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/config.h"
#include "common/config/rig.pb.h"
#include "common/rig.h"

namespace asparagus::fusion {

namespace {

bool Finite(double x) { return std::isfinite(x); }

// Whether `x` is within a small fraction of a pixel of an integer.
bool OnLattice(double x) { return std::abs(x - std::round(x)) < 1e-3; }

}  // namespace

namespace {

// The fields of FusionNodeConfig that TileSynchroniser reads.
const std::vector<std::string> kFields = {"pacing", "sync_wait_s", "adaptive_wait", "max_pending_instants"};

JoinOptions ToJoinOptions(const SyncOptions& o) {
  CheckConfigRules(o.config, "SyncOptions", kFields);
  JoinOptions j;
  j.sources = o.camera_ids;
  j.pacing = o.config.pacing();
  j.wait_ns = FromSeconds(o.config.sync_wait_s());
  j.max_pending = static_cast<int>(o.config.max_pending_instants());
  return j;
}

}  // namespace

SyncOptions ToSyncOptions(const config::FusionNodeConfig& config, const config::Rig& rig) {
  SyncOptions o;
  for (const auto& c : rig.camera()) o.camera_ids.push_back(c.id());
  o.region = ToTileGrid(rig.ground_region());
  o.config = config;
  return o;
}

TileSynchroniser::TileSynchroniser(SyncOptions options)
    : options_(std::move(options)), joiner_(ToJoinOptions(options_)) {
  const GroundGrid& r = options_.region;
  if (!(r.resolution_m_per_px > 0) || r.width_px <= 0 || r.height_px <= 0 ||
      !Finite(r.origin_x_m) || !Finite(r.origin_y_m)) {
    throw std::invalid_argument("SyncOptions: the region must have a positive size and resolution");
  }
  calibration_versions_.assign(options_.camera_ids.size(), std::set<uint32_t>{0});
  if (options_.config.has_adaptive_wait()) {
    const config::SyncWaitAdaptation& a = options_.config.adaptive_wait();
    adapt_min_ns_ = FromSeconds(a.min_s());
    adapt_margin_ns_ = FromSeconds(a.margin_s());
    if (adapt_min_ns_ > FromSeconds(options_.config.sync_wait_s())) {
      throw std::invalid_argument("SyncOptions: adaptive_wait.min_s must not exceed sync_wait_s, its bound");
    }
  }
}

void TileSynchroniser::Adapt(TimeNs stamp_ns, TimeNs now_ns, JoinAdded added) {
  const config::SyncWaitAdaptation& a = options_.config.adaptive_wait();
  const size_t window = a.window_tiles();
  const auto [first, is_first] = first_tile_ns_.try_emplace(stamp_ns, now_ns);
  if (is_first) {
    if (added != JoinAdded::kAccepted) first_tile_ns_.erase(first);
    // Enough instants to find the first tile of any tile that can still come.
    while (first_tile_ns_.size() > 4 * static_cast<size_t>(options_.config.max_pending_instants()) + 4) {
      first_tile_ns_.erase(first_tile_ns_.begin());
    }
    return;
  }
  if (added != JoinAdded::kAccepted && added != JoinAdded::kLate) return;
  delays_ns_.push_back(now_ns - first->second);
  if (delays_ns_.size() > window) delays_ns_.pop_front();
  if (delays_ns_.size() < window) return;
  std::vector<TimeNs> sorted(delays_ns_.begin(), delays_ns_.end());
  const size_t k = std::min(sorted.size() - 1, static_cast<size_t>(std::ceil(a.quantile() * sorted.size())) - 1);
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  joiner_.set_wait_ns(std::clamp(sorted[k] + adapt_margin_ns_, adapt_min_ns_, FromSeconds(options_.config.sync_wait_s())));
}

void TileSynchroniser::AcceptCalibrationVersion(const std::string& camera_id, uint32_t version) {
  const int camera = joiner_.SourceIndex(camera_id);
  if (camera >= 0) calibration_versions_[camera].insert(version);
}

void TileSynchroniser::Drop(uint64_t& counter, std::string reason) {
  ++counter;
  last_problem_ = std::move(reason);
}

bool TileSynchroniser::Check(const GroundTile& tile, int* camera) {
  const std::string who = "tile of camera '" + tile.camera_id + "' at " +
                          std::to_string(tile.trigger_stamp_ns) + " ns: ";
  *camera = joiner_.SourceIndex(tile.camera_id);
  if (*camera < 0) {
    Drop(counters_.unknown_camera, who + "camera not in the rig");
    return false;
  }
  const GroundGrid& g = tile.grid;
  const GroundGrid& r = options_.region;
  const Eigen::Vector3d& c = tile.camera_position_rig;
  if (!Finite(g.origin_x_m) || !Finite(g.origin_y_m) || !Finite(g.resolution_m_per_px) ||
      !c.allFinite()) {
    Drop(counters_.bad_geometry, who + "NaN or infinite region or camera position");
    return false;
  }
  if (!(c.z() > 0)) {
    Drop(counters_.bad_geometry, who + "camera position not above the ground (z <= 0)");
    return false;
  }
  if (std::abs(g.resolution_m_per_px - r.resolution_m_per_px) > 1e-9 * r.resolution_m_per_px + 1e-15) {
    Drop(counters_.bad_geometry, who + "resolution differs from the region's");
    return false;
  }
  const double u0 = (g.origin_x_m - r.origin_x_m) / r.resolution_m_per_px;
  const double v0 = (g.origin_y_m - r.origin_y_m) / r.resolution_m_per_px;
  if (!OnLattice(u0) || !OnLattice(v0) || g.width_px <= 0 || g.height_px <= 0 ||
      std::lround(u0) < 0 || std::lround(v0) < 0 || std::lround(u0) + g.width_px > r.width_px ||
      std::lround(v0) + g.height_px > r.height_px) {
    Drop(counters_.bad_geometry, who + "region off the tile grid's lattice or outside it (the ground region and its tile margin)");
    return false;
  }
  const cv::Mat& p = tile.probability;
  if (p.type() != CV_8UC1 || p.rows != g.height_px || p.cols != g.width_px) {
    Drop(counters_.wrong_size, who + "probability is not CV_8UC1 of " + std::to_string(g.width_px) +
                                   "x" + std::to_string(g.height_px) + " (data length " +
                                   std::to_string(p.total() * p.elemSize()) + ")");
    return false;
  }
  if (const std::string problem = tile.footprint.Problem(g); !problem.empty()) {
    Drop(counters_.wrong_size, who + problem);
    return false;
  }
  if (calibration_versions_[*camera].count(tile.calibration_version) == 0) {
    Drop(counters_.unknown_calibration,
         who + "unknown calibration version " + std::to_string(tile.calibration_version));
    return false;
  }
  return true;
}

std::vector<Instant> TileSynchroniser::ToInstants(StampJoiner<GroundTile>::Ready joined) {
  std::vector<Instant> instants;
  for (Joined<GroundTile>& j : joined) {
    Instant instant;
    instant.stamp_ns = j.stamp_ns;
    instant.first_tile_ns = j.first_part_ns;
    for (auto& tile : j.parts) {
      if (tile) instant.tiles.push_back(std::move(*tile));
    }
    for (int camera : j.missing) instant.missing_cameras.push_back(options_.camera_ids[camera]);
    ++(instant.degraded() ? counters_.instants_degraded : counters_.instants_complete);
    instants.push_back(std::move(instant));
  }
  return instants;
}

std::vector<Instant> TileSynchroniser::Add(GroundTile tile, TimeNs now_ns) {
  if (skip_through_ns_ && tile.trigger_stamp_ns <= *skip_through_ns_) {
    ++counters_.replayed;
    return {};
  }
  StampJoiner<GroundTile>::Ready ready;
  int camera = -1;
  if (!Check(tile, &camera)) return {};
  const std::string who = "tile of camera '" + tile.camera_id + "' at " + std::to_string(tile.trigger_stamp_ns) + " ns: ";
  const TimeNs stamp = tile.trigger_stamp_ns;
  const JoinAdded added = joiner_.Add(camera, stamp, std::move(tile), now_ns, &ready);
  if (options_.config.has_adaptive_wait() && options_.config.pacing() == config::REALTIME) Adapt(stamp, now_ns, added);
  switch (added) {
    case JoinAdded::kAccepted: ++counters_.accepted; break;
    case JoinAdded::kLate: Drop(counters_.late, who + "its instant was already fused"); break;
    case JoinAdded::kDuplicate: Drop(counters_.duplicate, who + "duplicate"); break;
    case JoinAdded::kOutOfOrder: Drop(counters_.out_of_order, who + "older than its previous tile"); break;
    case JoinAdded::kUnknownSource: Drop(counters_.unknown_camera, who + "camera not in the rig"); break;
  }
  return ToInstants(std::move(ready));
}

std::vector<Instant> TileSynchroniser::Poll(TimeNs now_ns) {
  StampJoiner<GroundTile>::Ready ready;
  joiner_.Poll(now_ns, &ready);
  return ToInstants(std::move(ready));
}

std::vector<Instant> TileSynchroniser::Expect(TimeNs stamp_ns, const std::vector<std::string>& camera_ids) {
  if (skip_through_ns_ && stamp_ns <= *skip_through_ns_) return {};
  std::vector<bool> delivers(options_.camera_ids.size(), false);
  for (const std::string& id : camera_ids) {
    const int camera = joiner_.SourceIndex(id);
    if (camera >= 0) delivers[camera] = true;
  }
  StampJoiner<GroundTile>::Ready ready;
  joiner_.Expect(stamp_ns, delivers, &ready);
  return ToInstants(std::move(ready));
}

}  // namespace asparagus::fusion
