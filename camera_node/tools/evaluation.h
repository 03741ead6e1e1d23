// Evaluation of probability maps against label images, and reading of labelled frames of a
// dataset (sim/README.md format). Tools only: these read files.
#pragma once

#include <opencv2/core/mat.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/frame.h"
#include "common/config/rig.pb.h"

namespace asparagus::camera {

// Histograms of map levels over spear and background pixels.
struct Separation {
  std::array<double, 256> spear{};
  std::array<double, 256> background{};

  // `labels`: binned labels of LabelsForMap (1 spear, 0 background, other values ignored).
  void Add(const cv::Mat& map, const cv::Mat& labels);
  // Probability that a random spear pixel has a higher level than a random background pixel
  // (ties count half); NaN without pixels of either class.
  double RocAuc() const;
  // Intersection over union of {level >= threshold} with the spear pixels.
  double IoU(int threshold) const;
  // The threshold of the best IoU.
  int BestThreshold() const;
};

// Labels of a 16-bit object-id image at the map's binning: 1 where all four pixels of a 2x2
// cell are objects, 0 where none is, 255 (ignored) on mixed cells. With `classes` (indexed by
// object id, see ObjectClasses), a cell is 1 or 0 when its four pixels are all of that class.
cv::Mat LabelsForMap(const cv::Mat& label_ids, const std::vector<uint8_t>* classes = nullptr);

// The class of each object id of a dataset's truth.pbtxt, for LabelsForMap: 1 for standing
// spears, 0 for weeds, fern stalks and hoses (what the map must not mark, as the soil), 255 (ignored)
// for lying spears (a spear's colour, told apart only by shape, in fusion). Throws
// std::runtime_error naming the file when it cannot be read.
// `clutter_class` replaces the 0 of weeds, fern stalks and hoses (255: ignore them).
std::vector<uint8_t> ObjectClasses(const std::string& dataset_dir, uint8_t clutter_class = 0);

struct LabelledFrame {
  std::string camera_id;
  config::PixelFormat pixel_format = config::PIXEL_FORMAT_UNSPECIFIED;
  // What the camera delivered (the rig's camera encoding; unset there: LINEAR).
  config::ColourEncoding encoding = config::LINEAR;
  int64_t frame_index = 0;
  std::string image_path, label_path;
};

// Every frame of a dataset with a label image, in camera then frame order. Throws
// std::runtime_error naming the file when rig.pbtxt or frames.csv cannot be read.
std::vector<LabelledFrame> ListLabelledFrames(const std::string& dataset_dir);
// Reads the frame PNG as a Frame; throws std::runtime_error naming the file.
Frame ReadFrame(const LabelledFrame& f);
cv::Mat ReadLabelIds(const LabelledFrame& f);

// A user's labelled photo: the image (any format cv::imread reads) and its mask, a PNG of the
// same size with 255 spear, 0 background, 128 ignore.
struct LabelledImage {
  std::string image_path, mask_path;
};
// Every image of `images_dir` (.png, .jpg, .jpeg, .bmp, .tif, .tiff) that has a mask of the same
// name with the extension .png in `masks_dir`, sorted by name. Throws std::runtime_error when a
// folder cannot be read or no image has a mask.
std::vector<LabelledImage> ListLabelledImages(const std::string& images_dir, const std::string& masks_dir);
// The image as an RGB8 frame (cropped to even size) and its mask binned like a map
// (LabelsForMap's rule: a 2x2 cell is 1 or 0 when its four pixels agree, else 255). Throws
// std::runtime_error naming the file on a missing, unreadable or mis-sized image or a mask with
// values other than 0, 128 and 255.
Frame ReadImageFrame(const LabelledImage& image);
cv::Mat ReadMaskForMap(const LabelledImage& image);

}  // namespace asparagus::camera
