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
#include "camera_node/frame.h"
#include "camera_node/learned_model.pb.h"

namespace asparagus::camera {

// Checks a learned model's cross-field rules; throws std::invalid_argument naming the problem.
void CheckLearnedModel(const config::LearnedModel& model);

// The map level at and above which a pixel counts as spear: options.working_threshold if set,
// else the method's own (CHROMA 128, PCA methods 192 = 2 sigma, LEARNED the model's).
int WorkingThreshold(config::MapMethod method, const config::MapOptions& options,
                     const config::LearnedModel* model);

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
  // or model.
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
  int working_threshold() const { return working_threshold_; }
  // Valid after a PAPER_PCA or GREEN_PCA map.
  const PcaState& pca_state() const { return pca_; }

 private:
  template <class RowSource>
  void Run(RowSource&& source, int width, int height, cv::Mat& map);
  template <class RowSource>
  void UpdatePca(RowSource& source, int width, int height);

  config::MapMethod method_;
  config::MapOptions options_;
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
  cv::Mat colour_, vertical_;
};

// The LEARNED colour features of a binned pixel (learned_model.proto).
std::array<double, 7> LearnedFeatures(double r, double g, double b);
// Bins per channel of the learned model's colour table (learned_model.proto).
constexpr int kColourTableBins = 32;
// The colour probability of the learned model for one pixel, in [0, 1].
double LearnedColourProbability(const config::LearnedModel& model, double r, double g, double b);

}  // namespace asparagus::camera
