#include "camera_node/tools/evaluation.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "common/config.h"
#include "common/rig.h"
#include "sim/dataset.h"
#include "sim/sim.pb.h"

namespace asparagus::camera {

void Separation::Add(const cv::Mat& map, const cv::Mat& labels) {
  CV_Assert(map.type() == CV_8UC1 && labels.type() == CV_8UC1 && map.size() == labels.size());
  for (int y = 0; y < map.rows; ++y) {
    const uint8_t* m = map.ptr<uint8_t>(y);
    const uint8_t* l = labels.ptr<uint8_t>(y);
    for (int x = 0; x < map.cols; ++x) {
      if (l[x] == 1) spear[m[x]] += 1;
      else if (l[x] == 0) background[m[x]] += 1;
    }
  }
}

double Separation::RocAuc() const {
  double below = 0, total_spear = 0, total_background = 0, sum = 0;
  for (int v = 0; v < 256; ++v) total_background += background[v];
  for (int v = 0; v < 256; ++v) {
    sum += spear[v] * (below + 0.5 * background[v]);
    below += background[v];
    total_spear += spear[v];
  }
  if (total_spear == 0 || total_background == 0) return std::numeric_limits<double>::quiet_NaN();
  return sum / (total_spear * total_background);
}

double Separation::IoU(int threshold) const {
  double tp = 0, fp = 0, fn = 0;
  for (int v = 0; v < 256; ++v) {
    if (v >= threshold) tp += spear[v], fp += background[v];
    else fn += spear[v];
  }
  return tp + fp + fn > 0 ? tp / (tp + fp + fn) : 0;
}

int Separation::BestThreshold() const {
  int best = 1;
  for (int t = 1; t < 256; ++t)
    if (IoU(t) > IoU(best)) best = t;
  return best;
}

cv::Mat LabelsForMap(const cv::Mat& ids, const std::vector<uint8_t>* classes) {
  CV_Assert(ids.type() == CV_16UC1 && ids.cols % 2 == 0 && ids.rows % 2 == 0);
  auto class_of = [&](uint16_t id) -> int {
    if (id == 0) return 0;
    if (!classes) return 1;
    return id < classes->size() ? (*classes)[id] : 255;
  };
  cv::Mat out(ids.rows / 2, ids.cols / 2, CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const uint16_t* a = ids.ptr<uint16_t>(2 * y);
    const uint16_t* b = ids.ptr<uint16_t>(2 * y + 1);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) {
      const int c = class_of(a[2 * x]);
      const bool same = c == class_of(a[2 * x + 1]) && c == class_of(b[2 * x]) && c == class_of(b[2 * x + 1]);
      o[x] = same ? static_cast<uint8_t>(c) : 255;
    }
  }
  return out;
}

std::vector<uint8_t> ObjectClasses(const std::string& dataset_dir, uint8_t clutter_class) {
  const std::string path = dataset_dir + "/truth.pbtxt";
  const auto truth = LoadConfig<sim::truth::Truth>(path);
  std::vector<uint8_t> classes;
  for (const auto& object : truth.object()) {
    if (object.id() >= classes.size()) classes.resize(object.id() + 1, 255);
    switch (object.kind()) {
      case sim::truth::UPRIGHT_SPEAR:
      case sim::truth::LEANING_SPEAR:
        classes[object.id()] = 1;
        break;
      case sim::truth::WEED:
      case sim::truth::FERN_STALK:
      case sim::truth::HOSE:
        classes[object.id()] = clutter_class;
        break;
      default:
        classes[object.id()] = 255;
    }
  }
  return classes;
}

std::vector<LabelledFrame> ListLabelledFrames(const std::string& dir) {
  const sim::Dataset dataset = sim::ReadDataset(dir);
  std::vector<LabelledFrame> out;
  for (const auto& camera : dataset.rig.camera())
    for (const sim::DatasetRow& row : dataset.rows) {
      LabelledFrame f{camera.id(), camera.pixel_format(),
                      camera.encoding() == config::SRGB ? config::SRGB : config::LINEAR, row.frame_index,
                      sim::FramePath(dir, camera.id(), row.frame_index), sim::LabelPath(dir, camera.id(), row.frame_index)};
      if (std::ifstream(f.label_path) && std::ifstream(f.image_path)) out.push_back(f);
    }
  return out;
}

Frame ReadFrame(const LabelledFrame& f) {
  Frame frame;
  frame.camera_id = f.camera_id;
  frame.frame_index = static_cast<uint64_t>(f.frame_index);
  frame.pixel_format = f.pixel_format;
  if (f.pixel_format == config::RGB8) {
    const cv::Mat bgr = cv::imread(f.image_path, cv::IMREAD_COLOR);
    if (!bgr.empty()) cv::cvtColor(bgr, frame.raw, cv::COLOR_BGR2RGB);
  } else {
    frame.raw = cv::imread(f.image_path, cv::IMREAD_GRAYSCALE);
  }
  if (frame.raw.empty()) throw std::runtime_error(f.image_path + ": cannot read the frame");
  return frame;
}

std::vector<LabelledImage> ListLabelledImages(const std::string& images_dir, const std::string& masks_dir) {
  namespace fs = std::filesystem;
  std::error_code error;
  for (const auto& dir : {images_dir, masks_dir})
    if (!fs::is_directory(dir, error)) throw std::runtime_error(dir + ": not a folder");
  std::vector<LabelledImage> out;
  for (const auto& entry : fs::directory_iterator(images_dir)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".bmp" && ext != ".tif" && ext != ".tiff") continue;
    const fs::path mask = fs::path(masks_dir) / (entry.path().stem().string() + ".png");
    if (fs::exists(mask)) out.push_back({entry.path().string(), mask.string()});
  }
  if (out.empty()) throw std::runtime_error(images_dir + ": no image has a mask of its name (.png) in " + masks_dir);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.image_path < b.image_path; });
  return out;
}

Frame ReadImageFrame(const LabelledImage& image) {
  const cv::Mat bgr = cv::imread(image.image_path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error(image.image_path + ": cannot read the image");
  Frame frame;
  frame.camera_id = image.image_path;
  frame.pixel_format = config::RGB8;
  cv::cvtColor(bgr(cv::Rect(0, 0, bgr.cols & ~1, bgr.rows & ~1)), frame.raw, cv::COLOR_BGR2RGB);
  return frame;
}

cv::Mat ReadMaskForMap(const LabelledImage& image) {
  const cv::Mat mask = cv::imread(image.mask_path, cv::IMREAD_GRAYSCALE);
  if (mask.empty()) throw std::runtime_error(image.mask_path + ": cannot read the mask");
  const cv::Mat bgr_size = cv::imread(image.image_path, cv::IMREAD_UNCHANGED);
  if (bgr_size.size() != mask.size())
    throw std::runtime_error(image.mask_path + ": mask is " + std::to_string(mask.cols) + "x" +
                             std::to_string(mask.rows) + ", its image " + std::to_string(bgr_size.cols) +
                             "x" + std::to_string(bgr_size.rows));
  cv::Mat ids(mask.rows & ~1, mask.cols & ~1, CV_16UC1);
  for (int y = 0; y < ids.rows; ++y)
    for (int x = 0; x < ids.cols; ++x) {
      const uint8_t v = mask.at<uint8_t>(y, x);
      if (v != 0 && v != 128 && v != 255)
        throw std::runtime_error(image.mask_path + ": value " + std::to_string(v) + " at (" + std::to_string(x) +
                                 ", " + std::to_string(y) + "); masks hold 255 spear, 0 background, 128 ignore");
      ids.at<uint16_t>(y, x) = v == 255 ? 1 : v == 0 ? 0 : 2;
    }
  const std::vector<uint8_t> classes = {0, 1, 255};  // id 2: ignore
  return LabelsForMap(ids, &classes);
}

cv::Mat ReadLabelIds(const LabelledFrame& f) {
  const cv::Mat ids = cv::imread(f.label_path, cv::IMREAD_UNCHANGED);
  if (ids.empty() || ids.type() != CV_16UC1)
    throw std::runtime_error(f.label_path + ": not a 16-bit single-channel label image");
  return ids;
}

}  // namespace asparagus::camera
