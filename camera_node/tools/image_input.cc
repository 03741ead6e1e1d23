#include "camera_node/tools/image_input.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "common/config.h"
#include "common/rig.h"

namespace asparagus::camera {
namespace {

namespace fs = std::filesystem;

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the image");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool IsJpeg(const std::vector<uint8_t>& b) { return b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF; }

// A whole JPEG ends with the end-of-image marker FF D9 (some writers pad a few bytes after it).
bool HasJpegEnd(const std::vector<uint8_t>& b) {
  const size_t from = b.size() > 64 ? b.size() - 64 : 0;
  for (size_t i = b.size() - 1; i > from; --i)
    if (b[i - 1] == 0xFF && b[i] == 0xD9) return true;
  return false;
}

// The rig camera of a dataset frame (<dataset>/<camera>/<n>.png), if the path is one.
std::optional<config::Camera> DatasetCamera(const std::string& path) {
  const fs::path p = fs::absolute(path);
  const fs::path rig = p.parent_path().parent_path() / "rig.pbtxt";
  std::error_code error;
  if (!fs::exists(rig, error)) return std::nullopt;
  const config::Rig r = LoadRig(rig.string());
  for (const auto& c : r.camera())
    if (c.id() == p.parent_path().filename().string()) return c;
  return std::nullopt;
}

// 16-bit to 8-bit by the bit depth the largest value needs; says what it did.
cv::Mat To8Bit(const cv::Mat& image, const std::string& path, std::vector<std::string>& notes) {
  double max = 0;
  cv::minMaxLoc(image.reshape(1), nullptr, &max);
  int bits = 8;
  while (bits < 16 && max > (1 << bits) - 1) bits += 2;
  const double full = (1 << bits) - 1;
  cv::Mat out;
  image.convertTo(out, CV_8U, 255 / full);
  notes.push_back(path + ": 16-bit image with values up to " + std::to_string(static_cast<int>(max)) + ": read as " +
                  std::to_string(bits) + "-bit data, scaled to 8 bits (x 255/" + std::to_string(static_cast<int>(full)) +
                  ")");
  return out;
}

}  // namespace

ImageInput ReadImageInput(const std::string& path, std::optional<config::ColourEncoding> encoding) {
  const std::vector<uint8_t> bytes = ReadBytes(path);
  if (bytes.empty()) throw std::runtime_error(path + ": empty file");
  if (IsJpeg(bytes) && !HasJpegEnd(bytes))
    throw std::runtime_error(path + ": truncated JPEG (no end-of-image marker): the file is incomplete");
  cv::Mat image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw std::runtime_error(path + ": not an image OpenCV can read (or a damaged file)");
  ImageInput in;
  if (image.depth() == CV_16U) image = To8Bit(image, path, in.notes);
  if (image.depth() != CV_8U)
    throw std::runtime_error(path + ": pixels of OpenCV depth " + std::to_string(image.depth()) +
                             "; camera_map reads 8- and 16-bit images");
  if (image.cols < 2 || image.rows < 2)
    throw std::runtime_error(path + ": " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                             " pixels; a map needs at least 2x2 (it bins 2x2 cells)");
  const std::optional<config::Camera> camera = DatasetCamera(path);
  if (image.channels() == 4) {
    cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
    in.notes.push_back(path + ": alpha channel dropped");
  }
  const cv::Mat even = image(cv::Rect(0, 0, image.cols & ~1, image.rows & ~1));
  in.frame.camera_id = path;
  if (image.channels() == 1) {
    if (!camera || camera->pixel_format() == config::RGB8)
      throw std::runtime_error(path + ": grayscale image (one channel); a colour map needs the camera's colour image");
    in.frame.pixel_format = camera->pixel_format();
    in.frame.raw = even.clone();
  } else if (image.channels() == 3) {
    in.frame.pixel_format = config::RGB8;
    cv::cvtColor(even, in.frame.raw, cv::COLOR_BGR2RGB);
  } else {
    throw std::runtime_error(path + ": " + std::to_string(image.channels()) + " channels; expected 1, 3 or 4");
  }
  if (encoding) {
    in.encoding = *encoding;
    in.notes.push_back(std::string("encoding ") + (in.encoding == config::SRGB ? "srgb" : "linear") + " (given)");
  } else if (camera) {
    in.encoding = camera->encoding() == config::SRGB ? config::SRGB : config::LINEAR;
    in.notes.push_back(std::string("encoding ") + (in.encoding == config::SRGB ? "srgb" : "linear") +
                       " (the dataset's rig camera " + camera->id() + ")");
  } else {
    in.encoding = config::SRGB;
    in.notes.push_back("encoding srgb (a photo, not a dataset frame; --encoding linear for a machine-vision camera's)");
  }
  return in;
}

}  // namespace asparagus::camera
