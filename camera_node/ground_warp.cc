#include "camera_node/ground_warp.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace asparagus::camera {
namespace {

constexpr int kFractionBits = 5;  // bilinear weights in 1/32 px, as OpenCV's fixed-point remap
constexpr int kFraction = 1 << kFractionBits;

// One tile pixel from its 2x2 neighbourhood (top-left p, map row stride w).
inline uint8_t Bilinear(const uint8_t* p, int w, uint16_t weight) {
  const int fx = weight & 0xff, fy = weight >> 8;
  const int top = p[0] * (kFraction - fx) + p[1] * fx;
  const int bottom = p[w] * (kFraction - fx) + p[w + 1] * fx;
  return static_cast<uint8_t>((top * kFraction + (bottom - top) * fy + (1 << (2 * kFractionBits - 1))) >>
                              (2 * kFractionBits));
}

void SpanScalar(const uint8_t* m, int w, const int32_t* offset, const uint16_t* weight, int n,
                uint8_t* out) {
  for (int i = 0; i < n; ++i) out[i] = Bilinear(m + offset[i], w, weight[i]);
}

// Eight tile pixels per step with two gathers (the four neighbours are two byte pairs). Reads up
// to 2 bytes past the bottom-right neighbour: callers guarantee them readable.
__attribute__((target("avx2"))) void SpanAvx2(const uint8_t* m, int w, const int32_t* offset,
                                               const uint16_t* weight, int n, uint8_t* out) {
  const __m256i low_byte = _mm256_set1_epi32(0xff);
  const __m256i round = _mm256_set1_epi32(1 << (2 * kFractionBits - 1));
  const __m256i pick = _mm256_setr_epi8(0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,
                                        0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256i o = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(offset + i));
    const __m256i t = _mm256_i32gather_epi32(reinterpret_cast<const int*>(m), o, 1);
    const __m256i b = _mm256_i32gather_epi32(reinterpret_cast<const int*>(m + w), o, 1);
    const __m256i wv =
        _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(weight + i)));
    const __m256i fx = _mm256_and_si256(wv, low_byte);
    const __m256i fy = _mm256_srli_epi32(wv, 8);
    const __m256i p00 = _mm256_and_si256(t, low_byte);
    const __m256i p01 = _mm256_and_si256(_mm256_srli_epi32(t, 8), low_byte);
    const __m256i p10 = _mm256_and_si256(b, low_byte);
    const __m256i p11 = _mm256_and_si256(_mm256_srli_epi32(b, 8), low_byte);
    const __m256i top = _mm256_add_epi32(_mm256_slli_epi32(p00, kFractionBits),
                                         _mm256_mullo_epi32(_mm256_sub_epi32(p01, p00), fx));
    const __m256i bottom = _mm256_add_epi32(_mm256_slli_epi32(p10, kFractionBits),
                                            _mm256_mullo_epi32(_mm256_sub_epi32(p11, p10), fx));
    const __m256i v = _mm256_srli_epi32(
        _mm256_add_epi32(_mm256_add_epi32(_mm256_slli_epi32(top, kFractionBits),
                                          _mm256_mullo_epi32(_mm256_sub_epi32(bottom, top), fy)),
                         round),
        2 * kFractionBits);
    const __m256i bytes = _mm256_shuffle_epi8(v, pick);
    const uint32_t lo = static_cast<uint32_t>(_mm256_extract_epi32(bytes, 0));
    const uint32_t hi = static_cast<uint32_t>(_mm256_extract_epi32(bytes, 4));
    std::memcpy(out + i, &lo, 4);
    std::memcpy(out + i + 4, &hi, 4);
  }
  SpanScalar(m, w, offset + i, weight + i, n - i, out + i);
}

}  // namespace

std::shared_ptr<const GroundWarp> GroundWarp::Build(const CameraCalibration& calibration,
                                                    const GroundGrid& region, int map_binning) {
  const CameraModel& m = calibration.model;
  const std::string who = "ground warp of camera '" + calibration.camera_id + "': ";
  if (m.width_px <= 0 || m.height_px <= 0 || m.fx_px <= 0 || m.fy_px <= 0)
    throw std::invalid_argument(who + "camera model needs a positive size and focal length");
  if (region.width_px <= 0 || region.height_px <= 0 || region.resolution_m_per_px <= 0)
    throw std::invalid_argument(who + "ground region needs a positive size and resolution");
  if (map_binning != 1 && map_binning != 2)
    throw std::invalid_argument(who + "map binning must be 1 or 2, is " +
                                std::to_string(map_binning));
  if (m.width_px % map_binning != 0 || m.height_px % map_binning != 0)
    throw std::invalid_argument(who + "image size not divisible by the map binning");

  std::shared_ptr<GroundWarp> warp(new GroundWarp);
  warp->calibration_ = calibration;
  warp->map_binning_ = map_binning;
  warp->map_width_ = m.width_px / map_binning;
  warp->map_height_ = m.height_px / map_binning;
  warp->H_ = GroundToImageHomography(m.K(), calibration.T_rig_cam);

  // The distortion polynomial folds back far outside the image; only points whose undistorted
  // radius is within that of the image corners can be seen.
  double max_radius2 = 0;
  for (const double x : {-0.5, m.width_px - 0.5})
    for (const double y : {-0.5, m.height_px - 0.5})
      max_radius2 = std::max(max_radius2,
                             m.Undistort({(x - m.cx_px) / m.fx_px, (y - m.cy_px) / m.fy_px})
                                 .squaredNorm());
  warp->max_radius2_ = max_radius2 * 1.05;

  // The visible part of the region: coarse scan, widened by the step, then exact.
  constexpr int kStep = 4;
  int u0 = region.width_px, v0 = region.height_px, u1 = -1, v1 = -1;
  for (int v = 0; v < region.height_px + kStep; v += kStep)
    for (int u = 0; u < region.width_px + kStep; u += kStep) {
      const int uc = std::min(u, region.width_px - 1), vc = std::min(v, region.height_px - 1);
      if (!warp->Project(region.ToGround({uc, vc}))) continue;
      u0 = std::min(u0, uc), v0 = std::min(v0, vc), u1 = std::max(u1, uc), v1 = std::max(v1, vc);
    }
  if (u1 < 0) throw std::invalid_argument(who + "the camera sees none of the ground region");
  u0 = std::max(0, u0 - kStep), v0 = std::max(0, v0 - kStep);
  u1 = std::min(region.width_px - 1, u1 + kStep), v1 = std::min(region.height_px - 1, v1 + kStep);

  struct Sample {
    int u, v;
    Eigen::Vector2d position;
  };
  std::vector<Sample> seen;
  int tu0 = u1 + 1, tv0 = v1 + 1, tu1 = -1, tv1 = -1;
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) {
      const auto p = warp->Project(region.ToGround({u, v}));
      if (!p) continue;
      seen.push_back({u, v, *p});
      tu0 = std::min(tu0, u), tv0 = std::min(tv0, v), tu1 = std::max(tu1, u), tv1 = std::max(tv1, v);
    }
  warp->tile_grid_ = region;
  warp->tile_grid_.origin_x_m = region.origin_x_m + tu0 * region.resolution_m_per_px;
  warp->tile_grid_.origin_y_m = region.origin_y_m + tv0 * region.resolution_m_per_px;
  warp->tile_grid_.width_px = tu1 - tu0 + 1;
  warp->tile_grid_.height_px = tv1 - tv0 + 1;
  if (warp->tile_grid_.width_px > 65535 || warp->tile_grid_.height_px > 65535) {
    throw std::invalid_argument("GroundWarp: camera '" + calibration.camera_id + "' sees a tile of " +
                                std::to_string(warp->tile_grid_.width_px) + "x" +
                                std::to_string(warp->tile_grid_.height_px) +
                                " px; footprints are 16-bit (at most 65535 px a side)");
  }

  // Positions are within [-0.5, size - 0.5]; the 2x2 neighbourhood is clamped into the map
  // (replicating the border), so sampling never reads outside it.
  const int w = warp->map_width_, h = warp->map_height_;
  warp->offset_.reserve(seen.size());
  warp->weight_.reserve(seen.size());
  for (const Sample& s : seen) {
    const double x = std::clamp(s.position.x(), 0.0, w - 1.0);
    const double y = std::clamp(s.position.y(), 0.0, h - 1.0);
    int ix = std::min(static_cast<int>(x), w - 2), iy = std::min(static_cast<int>(y), h - 2);
    int fx = static_cast<int>(std::lround((x - ix) * kFraction));
    int fy = static_cast<int>(std::lround((y - iy) * kFraction));
    const int u = s.u - tu0, v = s.v - tv0;
    auto& spans = warp->spans_;
    if (spans.empty() || spans.back().v != v || spans.back().u1 != u)
      spans.push_back({v, u, u, warp->offset_.size()});
    spans.back().u1 = u + 1;
    warp->offset_.push_back(iy * w + ix);
    warp->weight_.push_back(static_cast<uint16_t>(fx | (fy << 8)));
  }
  for (const Span& s : warp->spans_) {
    warp->footprint_.spans.push_back(
        {static_cast<uint16_t>(s.v), static_cast<uint16_t>(s.u0), static_cast<uint16_t>(s.u1)});
  }
  return warp;
}

std::optional<Eigen::Vector2d> GroundWarp::Project(const Eigen::Vector2d& g) const {
  const Eigen::Vector3d h = H_ * Eigen::Vector3d(g.x(), g.y(), 1);
  // H's last row is that of T_cam_rig times K's (0, 0, 1): h.z is the depth.
  if (h.z() <= 1e-9) return std::nullopt;
  const CameraModel& m = calibration_.model;
  const Eigen::Vector2d n((h.x() / h.z() - m.cx_px) / m.fx_px, (h.y() / h.z() - m.cy_px) / m.fy_px);
  if (n.squaredNorm() > max_radius2_) return std::nullopt;
  const Eigen::Vector2d d = m.Distort(n);
  const Eigen::Vector2d pixel(m.fx_px * d.x() + m.cx_px, m.fy_px * d.y() + m.cy_px);
  if (!m.InImage(pixel)) return std::nullopt;
  // Binned pixel x covers full pixels b x .. b x + b - 1: its centre is at b x + (b - 1) / 2.
  const double offset = (map_binning_ - 1) / 2.0;
  return Eigen::Vector2d((pixel.x() - offset) / map_binning_, (pixel.y() - offset) / map_binning_);
}

std::optional<Eigen::Vector2d> GroundWarp::MapPosition(int u, int v) const {
  const auto span = std::lower_bound(spans_.begin(), spans_.end(), std::make_pair(v, u),
                                     [](const Span& s, const std::pair<int, int>& key) {
                                       return std::make_pair(s.v, s.u1 - 1) < key;
                                     });
  if (span == spans_.end() || span->v != v || u < span->u0 || u >= span->u1) return std::nullopt;
  const size_t i = span->first + static_cast<size_t>(u - span->u0);
  const int x = offset_[i] % map_width_, y = offset_[i] / map_width_;
  return Eigen::Vector2d(x + (weight_[i] & 0xff) / double(kFraction),
                         y + (weight_[i] >> 8) / double(kFraction));
}

void GroundWarp::Apply(const cv::Mat& map, cv::Mat& tile) const {
  if (map.type() != CV_8UC1 || map.cols != map_width_ || map.rows != map_height_)
    throw std::invalid_argument("ground warp of camera '" + calibration_.camera_id +
                                "': map of " + std::to_string(map.cols) + "x" +
                                std::to_string(map.rows) + " type " + std::to_string(map.type()) +
                                ", expected " + std::to_string(map_width_) + "x" +
                                std::to_string(map_height_) + " CV_8UC1");
  // Offsets assume rows of map_width_ bytes.
  const cv::Mat dense = map.isContinuous() ? map : map.clone();
  tile.create(tile_grid_.height_px, tile_grid_.width_px, CV_8UC1);
  // Row by row, not setTo: cv::Mat::setTo allocates on every call, and the frame path must not.
  for (int v = 0; v < tile.rows; ++v) std::memset(tile.ptr<uint8_t>(v), 0, tile.cols);
  const uint8_t* m = dense.ptr<uint8_t>();
  const int w = map_width_;
  // The gathers read 4 bytes at the bottom-right neighbour pair: 2 past the map's last pixel
  // unless the allocation goes on (CameraPipeline pads its map by a row).
  static const bool avx2 = __builtin_cpu_supports("avx2");
  const bool padded = dense.datalimit - dense.data >= static_cast<ptrdiff_t>(dense.total()) + 4;
  const auto span = avx2 && padded ? SpanAvx2 : SpanScalar;
  for (const Span& s : spans_)
    span(m, w, offset_.data() + s.first, weight_.data() + s.first, s.u1 - s.u0,
         tile.ptr<uint8_t>(s.v) + s.u0);
}

}  // namespace asparagus::camera
