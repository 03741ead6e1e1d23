// Paper procedure 1 and its alternatives: the spear-probability map of a frame.
//
// Every method maps a 2x2-binned image (decode.h, BinRow) to an 8-bit map of the same size:
// 0 = surely no spear, 255 = surely spear, the working threshold (WorkingThreshold) separating
// spear from background. The normalisation of each method is stated in camera_node/README.md.
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "camera_node/camera_node_config.pb.h"
#include "common/frame.h"
#include "camera_node/learned_model.pb.h"

namespace asparagus::camera {

// Checks a learned model's cross-field rules; throws std::invalid_argument naming the problem.
void CheckLearnedModel(const config::LearnedModel& model);

// The map level at and above which a pixel counts as spear: options.working_threshold if set,
// else the method's own (CHROMA 128, PCA methods 192 = 2 sigma, LEARNED the model's).
int WorkingThreshold(config::MapMethod method, const config::MapOptions& options,
                     const config::LearnedModel* model);

// The soil-normalised colour cells of learned_model.proto (SoilNormalisedTable). Per frame,
// Estimate() takes the soil's colour (each channel's median) from a sample of the frame and
// builds three 256-entry tables from a channel's value to its quantised log relative to the soil
// (kSoilSteps steps of one chroma bin); a pixel's cell is then a function of its three steps,
// tabulated once (kSoilSteps^3 entries), so a map costs three small lookups and one big one.
class SoilCells {
 public:
  static constexpr int kSoilSteps = 64;  // per channel: +-32 chroma bins around the soil
  // Throws std::invalid_argument on an unusable geometry.
  SoilCells(const config::SoilNormalisedTable& geometry, config::ColourEncoding encoding);
  // The soil from every 8th pixel of every 8th row; `row(y, r, g, b)` fills one binned row.
  // Defined in probability_map.cc for its row sources.
  template <class RowSource>
  void Estimate(RowSource&& row, int width, int height);
  // The cell of each pixel (after Estimate).
  void Row(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, uint16_t* cells) const;
  // The index into StepTable of each pixel (after Estimate).
  void StepRow(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, uint32_t* steps) const;
  // The cell of each of the kSoilSteps^3 step triples, index (r_step * 64 + g_step) * 64 + b_step.
  const std::vector<uint16_t>& step_cells() const { return step_cells_; }
  int cell_count() const { return cells_; }
  // The soil's colour of the last Estimate: each channel's median of ln(linear / 255).
  std::array<double, 3> soil_log() const;
  // Per channel: value -> step (valid after Estimate).
  const std::array<std::array<uint8_t, 256>, 3>& steps() const { return steps_; }

 private:
  std::array<int32_t, 256> log_{};  // ln(linear(code) / 255) * unit_
  double unit_ = 0;                 // fixed-point units per unit of ln (16 per chroma bin)
  int cells_ = 0;
  std::array<int32_t, 3> median_{};
  std::array<std::array<uint8_t, 256>, 3> steps_{};
  std::vector<uint16_t> step_cells_;
  std::vector<uint8_t> r_, g_, b_;
  std::array<std::vector<int32_t>, 3> sample_;
};

// The binned image's soil-normalised cells (CV_16UC1) for an RGB image (CV_8UC3, R, G, B), as the
// LEARNED map computes them (camera_train uses this).
cv::Mat SoilNormalisedCells(const config::SoilNormalisedTable& geometry,
                            config::ColourEncoding encoding, const cv::Mat& rgb);

// Linear light (0..255) of an sRGB-encoded 8-bit value (IEC 61966-2-1).
double SrgbToLinear(double code);

// The colour statistics a PCA map used for the last frame (tests, diagnostics). Features are the
// gamma-corrected YCbCr channels in [0, 1].
struct PcaState {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  // Unit axis the map projects on, and the spread along it (sqrt of the variance).
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  double sigma = 0;
};

// Computes maps with one method. Stateful for GREEN_PCA (its smoothing): use one instance per
// camera and feed the frames in order; every other method is a pure function of the frame.
// Deterministic: the same frames in the same order give bit-identical maps.
class ProbabilityMapper {
 public:
  // `model` is required for LEARNED (copied); throws std::invalid_argument on a missing method
  // or model. options.input_encoding unset means LINEAR here (camera_node resolves it from the
  // rig camera before).
  ProbabilityMapper(config::MapMethod method, const config::MapOptions& options,
                    const config::LearnedModel* model = nullptr);

  // The map of a frame at binned resolution (raw.cols / 2 x raw.rows / 2, CV_8UC1), computed in
  // one fused pass from the raw pixels. Throws std::invalid_argument on a malformed frame.
  void Compute(const Frame& frame, cv::Mat& map);
  // The map of an RGB image (CV_8UC3, R, G, B) at its own resolution, without binning.
  void ComputeRgb(const cv::Mat& rgb, cv::Mat& map);

  // Forgets the GREEN_PCA smoothing (a new scene, a new camera).
  void Reset();
  config::MapMethod method() const { return method_; }
  config::ColourEncoding encoding() const { return encoding_; }
  // Valid after a LEARNED map with a soil table.
  const SoilCells* soil_cells() const { return soil_ ? &*soil_ : nullptr; }
  int working_threshold() const { return working_threshold_; }
  // Valid after a PAPER_PCA or GREEN_PCA map.
  const PcaState& pca_state() const { return pca_; }

 private:
  template <class RowSource>
  void Run(RowSource&& source, int width, int height, cv::Mat& map);
  template <class RowSource>
  void UpdatePca(RowSource& source, int width, int height);
  void BuildSoilLut();

  config::MapMethod method_;
  config::MapOptions options_;
  config::ColourEncoding encoding_ = config::LINEAR;
  std::optional<std::array<uint8_t, 256>> decode_;  // SRGB to linear, for the other methods
  std::optional<SoilCells> soil_;
  std::vector<uint8_t> soil_levels_;  // LEARNED with a soil table: the level of each step triple
  config::LearnedModel model_;
  int working_threshold_ = 128;
  std::array<int32_t, 3> chroma_weights_{};
  int32_t chroma_offset_ = 0;
  std::array<double, 256> gamma_lut_{};
  std::array<std::array<int32_t, 256>, 3> pca_lut_{};
  std::vector<uint8_t> colour_lut_;  // LEARNED: 64^3 colour probabilities
  PcaState pca_;
  bool have_smoothed_ = false;
  Eigen::Vector3d smoothed_mean_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d smoothed_moment_ = Eigen::Matrix3d::Zero();
  std::vector<uint8_t> r_, g_, b_, t0_, t1_, t2_;
  cv::Mat colour_;
  std::vector<uint16_t> column_sum_;
  std::vector<uint8_t> mean_;
};

// The LEARNED colour features of a binned pixel (learned_model.proto).
std::array<double, 7> LearnedFeatures(double r, double g, double b);
// Bins per channel of the learned model's colour table (learned_model.proto).
constexpr int kColourTableBins = 32;
// The colour probability of the learned model for one pixel, in [0, 1].
double LearnedColourProbability(const config::LearnedModel& model, double r, double g, double b);

}  // namespace asparagus::camera
