// Rendering of the scene through each camera model: ray casting of the ground plane and of the
// objects' cones (only inside their projected bounding boxes), supersampled near object edges,
// lit by the enclosure's lamps, with sensor noise, in the camera's pixel format.
#pragma once

#include <opencv2/core/mat.hpp>

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "sim/motion.h"
#include "sim/scene.h"

namespace asparagus::sim {

// A lamp of the enclosure, moving with the rig; a disk of radius_m (soft shadows) emitting
// downward with a cosine lobe.
struct Lamp {
  Eigen::Vector3d position_rig = Eigen::Vector3d::Zero();
  double power = 1;     // relative to the other lamps
  double radius_m = 0.05;
};

struct LightingOptions {
  // Six lamps 0.8 m above the ground around the patch.
  std::vector<Lamp> lamps = {{{0.5, 0.4, 0.8}, 1, 0.05},   {{0, 0.45, 0.8}, 1, 0.05},  {{-0.5, 0.4, 0.8}, 1, 0.05},
                             {{0.5, -0.55, 0.8}, 1, 0.05}, {{0, -0.6, 0.8}, 1, 0.05}, {{-0.5, -0.55, 0.8}, 1, 0.05}};
  double colour_temperature_k = 5000;
  // Light bounced by the enclosure walls, relative to the lamps' irradiance at the rig origin.
  double ambient = 0.12;
  // Per-frame random variation of each lamp's intensity (relative standard deviation).
  double flicker = 0.015;
  // Soft shadows of objects on the ground (objects themselves are not shadowed).
  bool shadows = true;
  // Stray daylight entering under the enclosure's skirt at rig y = daylight_edge_y_m, fading
  // over daylight_reach_m inward; strength relative to the lamps (0: off); varies per frame by 10%.
  double daylight_leak = 0;
  double daylight_temperature_k = 6500;
  double daylight_edge_y_m = 0.55;
  double daylight_reach_m = 0.5;
  // Sunlight through gaps in the cover (0: off): parallel light of sun_temperature_k from
  // sun_elevation_deg above the horizon (azimuth sun_azimuth_deg in the field frame), strength
  // relative to the lamps, falling on bands of the field sun_band_m wide every sun_period_m along
  // x (soft edges). It lights objects and the soil's clods in the bands; nothing casts a shadow
  // in it.
  double sun = 0;
  double sun_temperature_k = 5500;
  double sun_elevation_deg = 35;
  double sun_azimuth_deg = 60;
  double sun_period_m = 0.9;
  double sun_band_m = 0.35;
  // Lens vignetting: relative illumination cos(theta)^(4 * vignetting) off the optical axis.
  double vignetting = 0.5;
  // Geometry tests: every surface shows its plain reflectance (no lamps, patterns, vignetting).
  bool unlit = false;
};

struct SensorOptions {
  // Digital number of a white (reflectance 1) surface under the lamps' irradiance at the rig
  // origin, before vignetting; 255 * exposure.
  double exposure = 1.0;
  double exposure_jitter = 0.005;  // per frame and camera, relative standard deviation
  // Shot noise variance = signal_dn * dn_per_electron; plus read noise.
  double dn_per_electron = 0.12;
  double read_noise_dn = 1.2;
  bool noise = true;
  // Relative channel sensitivities (R, G, B) of the sensor.
  std::array<double, 3> channel_gain{1, 1, 1};
  // What the camera delivers: linear digital numbers (machine-vision default), or the sRGB
  // transfer curve applied to DN / 255 after the noise, as a photo camera does.
  enum class Encoding : uint8_t { kLinear, kSrgb };
  Encoding encoding = Encoding::kLinear;
  // 1..100: each RGB8 image is JPEG-compressed at this quality and decoded again (a camera or
  // a link that delivers JPEG); 0: off. Needs the RGB8 pixel format.
  int jpeg_quality = 0;
};

// A chessboard of inner_cols x inner_rows inner corners and square_m squares with a white
// border of one square. Board frame: origin at the first inner corner, x along the columns, y
// along the rows, z = 0 on the board's face (OpenCV's convention for object points).
struct Board {
  int inner_cols = 9;
  int inner_rows = 6;
  double square_m = 0.05;
};

struct RenderOptions {
  LightingOptions lighting;
  SensorOptions sensor;
  // Supersampling per axis for pixels inside an object's (or the board's) projected bounding box.
  int aa_per_axis = 3;
  // Also render the label image (16-bit object id at each pixel centre, 0: ground or board).
  bool labels = false;
  // Worker threads per image (0: all cores). Images do not depend on it.
  int threads = 1;
  // Plain ground of this reflectance instead of the procedural soil (geometry tests).
  std::optional<std::array<float, 3>> plain_ground_rgb;
  // Calibration-board sequences: the board drawn at FrameState::T_rig_board.
  std::optional<Board> board;
  // Seeds the frame-to-frame variation and the sensor noise.
  uint64_t noise_seed = 0;

  std::string Problems() const;  // empty when usable
};

struct CameraImage {
  // In the camera's pixel format: CV_8UC1 for BAYER_RG8 (RGGB) and MONO8, CV_8UC3 (R, G, B order)
  // for RGB8; empty for a dropped frame.
  cv::Mat raw;
  // CV_16UC1 object ids when RenderOptions::labels, else empty.
  cv::Mat labels;
};

// Renders one scene for the cameras of one rig. Construction precomputes each camera's pixel
// rays (undistortion); Render is const and may be called from several threads.
class Renderer {
 public:
  // Cameras, intrinsics and pixel formats are taken from `rig`; their poses come with each frame.
  // Throws std::invalid_argument naming the problem.
  Renderer(const Scene& scene, const config::Rig& rig, const RenderOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Camera `camera` (rig order) at `frame`, seen from T_field_cam = frame.T_field_rig *
  // frame.T_rig_cam[camera]. Returns empty images when the frame is not delivered.
  CameraImage Render(const FrameState& frame, int camera) const;
  // All cameras of the rig.
  std::vector<CameraImage> RenderAll(const FrameState& frame) const;

  const Scene& scene() const;
  const RenderOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The sRGB transfer curve (IEC 61966-2-1) of a linear value in [0, 1].
double SrgbEncode(double linear);

// Linear RGB of a black body at `kelvin` (1000-40000 K), normalised to unit luminance.
std::array<double, 3> ColourTemperature(double kelvin);

}  // namespace asparagus::sim
