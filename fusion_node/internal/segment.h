// Segmentation of one camera's tile into arms (HypothesisFinder's first stage): cells at or above
// the tile's working threshold, reduced by `binning`, joined into 8-connected blobs (gaps up to
// closing_diameter_m bridged); each blob's line by weighted PCA, refit before a cut by the edge of
// sight and to the near part of two arms end to end, its tip walked, and a wide blob split into
// two lines (a clump).
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"
#include "fusion_node/internal/arm_fit.h"
#include "fusion_node/internal/seen_cells.h"

namespace asparagus::fusion::internal {

class Segmenter {
 public:
  // `region_resolution_m_per_px`: the tiles' resolution, which sets the bridged gap in cells.
  Segmenter(const config::FusionHypotheses& o, double region_resolution_m_per_px);

  // Appends the arms of `tile` (camera index `camera`) to `arms`: each blob's, then the two lines
  // of each blob split as a clump. Throws std::invalid_argument on a footprint that does not fit.
  void Segment(const GroundTile& tile, int camera, std::vector<Arm>& arms);

  // The cells each camera (by id) saw whole in its last segmented tile.
  const std::map<std::string, SeenCells>& seen() const { return seen_; }
  // Gaps of up to this many cells within and between rows are bridged.
  int gap_cells() const { return gap_cells_; }

  // A horizontal run [x0, x1) of spear cells of row y (gaps bridged), with its union-find parent.
  struct Run {
    int y, x0, x1;
    int parent;
  };

 private:
  bool Reduce(const cv::Mat& probability);
  void FindRuns(uint8_t level);
  void JoinRuns();
  std::vector<Moments> SumMoments(const SeenCells& seen);
  bool ArmsFromBlobs(const GroundTile& tile, int camera, const CellGrid& cells, std::vector<Moments>& m,
                     std::vector<Geometry>* geo, std::vector<Arm>& arms) const;
  void SetExtents(const std::vector<Geometry>& geo, std::vector<Moments>* m);
  void SplitWideBlobs(const GroundTile& tile, const SeenCells& seen, const std::vector<Moments>& m,
                      const std::vector<Geometry>& own, std::vector<Arm>& arms);

  // Split's stages. Appends the two lines of blob `blob` (its arm: arms[index]) if it holds two
  // arms side by side. `own`: the blob's own line and spread across it, before any refit or prior.
  void Split(const GroundTile& tile, const SeenCells& seen, int blob, int index, const Geometry& own,
             std::vector<Arm>& arms);
  double HalvesSpreadRatio(int blob, const Eigen::Vector2d& c0, const Eigen::Vector2d& normal0) const;
  void GatherCells(int blob);
  bool TwoLines(const Eigen::Vector2d& axis0, Eigen::Vector2d c[2], Eigen::Vector2d axis[2]);
  bool OwnSpan(int k, const Eigen::Vector2d& c, const Eigen::Vector2d& axis, double* s_lo, double* s_hi);
  bool PartArm(const GroundTile& tile, const SeenCells& seen, const CellGrid& cells, int k, const Eigen::Vector2d& c,
               const Eigen::Vector2d& axis, double sigma_minor_m, Arm* a);

  config::FusionHypotheses o_;
  int binning_ = 1;
  int gap_cells_ = 0;
  std::map<std::string, SeenCells> seen_;  // by camera id
  cv::Mat small_;
  int sw_ = 0, sh_ = 0;  // small_'s size
  std::vector<Run> runs_;
  std::vector<int> row_start_;
  std::vector<int> root_;  // each run's blob
  std::vector<int> blob_start_, blob_runs_, blob_fill_;  // runs by blob (Split)
  std::vector<Eigen::Vector3d> cells_;  // Split's work buffers: x, y (cells), level
  std::vector<double> along_;
  std::vector<uint8_t> side_;
};

}  // namespace asparagus::fusion::internal
