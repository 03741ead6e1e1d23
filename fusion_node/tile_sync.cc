#include "fusion_node/tile_sync.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace asparagus::fusion {

cv::Mat WrapTileBytes(const std::vector<uint8_t>& data, uint32_t width_px, uint32_t height_px) {
  auto* bytes = const_cast<uint8_t*>(data.data());
  if (data.empty()) return cv::Mat();
  if (static_cast<uint64_t>(width_px) * height_px == data.size()) {
    return cv::Mat(static_cast<int>(height_px), static_cast<int>(width_px), CV_8UC1, bytes);
  }
  return cv::Mat(1, static_cast<int>(data.size()), CV_8UC1, bytes);
}

namespace {

bool Finite(double x) { return std::isfinite(x); }

// Whether `x` is within a small fraction of a pixel of an integer.
bool OnLattice(double x) { return std::abs(x - std::round(x)) < 1e-3; }

}  // namespace

TileSynchroniser::TileSynchroniser(SyncOptions options) : options_(std::move(options)) {
  if (options_.camera_ids.empty()) throw std::invalid_argument("SyncOptions: no cameras");
  for (size_t i = 0; i < options_.camera_ids.size(); ++i) {
    if (!camera_index_.emplace(options_.camera_ids[i], static_cast<int>(i)).second) {
      throw std::invalid_argument("SyncOptions: camera id '" + options_.camera_ids[i] +
                                  "' appears twice");
    }
  }
  const GroundGrid& r = options_.region;
  if (!(r.resolution_m_per_px > 0) || r.width_px <= 0 || r.height_px <= 0 ||
      !Finite(r.origin_x_m) || !Finite(r.origin_y_m)) {
    throw std::invalid_argument("SyncOptions: the region must have a positive size and resolution");
  }
  if (options_.sync_wait_ns <= 0) throw std::invalid_argument("SyncOptions: sync_wait_ns must be > 0");
  if (options_.max_pending < 1) throw std::invalid_argument("SyncOptions: max_pending must be >= 1");
  calibration_versions_.assign(options_.camera_ids.size(), std::set<uint32_t>{0});
  last_stamp_.assign(options_.camera_ids.size(), std::numeric_limits<TimeNs>::min());
}

void TileSynchroniser::AcceptCalibrationVersion(const std::string& camera_id, uint32_t version) {
  const auto it = camera_index_.find(camera_id);
  if (it != camera_index_.end()) calibration_versions_[it->second].insert(version);
}

void TileSynchroniser::Drop(uint64_t& counter, std::string reason) {
  ++counter;
  last_problem_ = std::move(reason);
}

bool TileSynchroniser::Check(const GroundTile& tile, int* camera) {
  const std::string who = "tile of camera '" + tile.camera_id + "' at " +
                          std::to_string(tile.stamp_ns) + " ns: ";
  const auto it = camera_index_.find(tile.camera_id);
  if (it == camera_index_.end()) {
    Drop(counters_.unknown_camera, who + "camera not in the rig");
    return false;
  }
  *camera = it->second;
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

Instant TileSynchroniser::Emit(std::map<TimeNs, Pending>::iterator it) {
  Instant instant;
  instant.stamp_ns = it->first;
  Pending& p = it->second;
  for (size_t i = 0; i < p.tiles.size(); ++i) {
    if (p.present[i]) {
      instant.tiles.push_back(std::move(p.tiles[i]));
    } else {
      instant.missing_cameras.push_back(options_.camera_ids[i]);
    }
  }
  ++(instant.degraded() ? counters_.instants_degraded : counters_.instants_complete);
  fused_any_ = true;
  last_fused_ns_ = it->first;
  pending_.erase(it);
  return instant;
}

std::vector<Instant> TileSynchroniser::Add(GroundTile tile, TimeNs now_ns) {
  std::vector<Instant> ready;
  int camera = -1;
  if (!Check(tile, &camera)) return ready;
  const TimeNs stamp = tile.stamp_ns;
  if (fused_any_ && stamp <= last_fused_ns_) {
    Drop(counters_.late, "tile of camera '" + tile.camera_id + "' at " + std::to_string(stamp) +
                             " ns: its instant was already fused");
    return ready;
  }
  auto it = pending_.find(stamp);
  if (it != pending_.end() && it->second.present[camera]) {
    Drop(counters_.duplicate, "tile of camera '" + tile.camera_id + "' at " +
                                  std::to_string(stamp) + " ns: duplicate");
    return ready;
  }
  if (stamp < last_stamp_[camera]) {
    Drop(counters_.out_of_order, "tile of camera '" + tile.camera_id + "' at " +
                                     std::to_string(stamp) + " ns: older than its previous tile");
    return ready;
  }
  if (it == pending_.end()) {
    if (static_cast<int>(pending_.size()) >= options_.max_pending) {
      ready.push_back(Emit(pending_.begin()));
      if (stamp <= last_fused_ns_) {  // older than every pending instant
        Drop(counters_.late, "tile of camera '" + tile.camera_id + "' at " +
                                 std::to_string(stamp) + " ns: older than all pending instants");
        return ready;
      }
    }
    Pending p;
    p.first_arrival_ns = now_ns;
    p.tiles.resize(options_.camera_ids.size());
    p.present.assign(options_.camera_ids.size(), false);
    it = pending_.emplace(stamp, std::move(p)).first;
  }
  last_stamp_[camera] = stamp;
  ++counters_.accepted;
  Pending& p = it->second;
  p.tiles[camera] = std::move(tile);
  p.present[camera] = true;
  ++p.count;
  if (p.count == static_cast<int>(options_.camera_ids.size())) {
    // Cameras deliver in stamp order, so older incomplete instants can no longer complete.
    while (pending_.begin() != it) ready.push_back(Emit(pending_.begin()));
    ready.push_back(Emit(it));
  }
  return ready;
}

std::vector<Instant> TileSynchroniser::Poll(TimeNs now_ns) {
  std::vector<Instant> ready;
  // The newest expired instant; everything older goes with it to keep the output in order.
  auto last_expired = pending_.end();
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    if (now_ns - it->second.first_arrival_ns >= options_.sync_wait_ns) last_expired = it;
  }
  if (last_expired == pending_.end()) return ready;
  const TimeNs until = last_expired->first;
  while (!pending_.empty() && pending_.begin()->first <= until) ready.push_back(Emit(pending_.begin()));
  return ready;
}

}  // namespace asparagus::fusion
