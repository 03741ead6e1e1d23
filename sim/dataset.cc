#include "sim/dataset.h"

#include <google/protobuf/text_format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"

namespace asparagus::sim {
namespace fs = std::filesystem;
namespace {

constexpr const char* kCsvHeader = "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz,delivered_mask";

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WritePng(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, 1});
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot write " + path + ": " + e.what());
  }
  if (!ok) throw std::runtime_error("cannot write " + path);
}

std::string Pad(int64_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06" PRId64 ".png", index);
  return name;
}

}  // namespace

std::string FramePath(const std::string& dir, const std::string& camera_id, int64_t frame_index) {
  return (fs::path(dir) / camera_id / Pad(frame_index)).string();
}

std::string LabelPath(const std::string& dir, const std::string& camera_id, int64_t frame_index) {
  return (fs::path(dir) / camera_id / "labels" / Pad(frame_index)).string();
}

DatasetWriter::DatasetWriter(const std::string& dir, const config::Rig& rig, bool labels)
    : dir_(dir), rig_(rig), labels_(labels) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  for (config::Camera& cam : *rig_.mutable_camera()) {
    cam.mutable_dataset()->set_path(".");
    cam.mutable_dataset()->set_realtime(true);
    const fs::path folder = fs::path(dir) / cam.id() / (labels ? "labels" : "");
    fs::create_directories(folder, ec);
    if (ec) throw std::runtime_error("cannot create " + folder.string() + ": " + ec.message());
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(rig_, &text);
  WriteText((fs::path(dir) / "rig.pbtxt").string(),
            "# True nominal calibration of the simulated rig (common/config/rig.proto, sim/README.md).\n" + text);
  const std::string csv = (fs::path(dir) / "frames.csv").string();
  csv_.open(csv, std::ios::binary);
  if (!csv_) throw std::runtime_error("cannot write " + csv);
  csv_ << kCsvHeader << "\n";
}

void DatasetWriter::WriteFrame(const FrameState& frame, const std::vector<CameraImage>& images) {
  if (static_cast<int>(images.size()) != rig_.camera_size()) {
    throw std::invalid_argument("DatasetWriter::WriteFrame: " + std::to_string(images.size()) + " images for " +
                                std::to_string(rig_.camera_size()) + " cameras");
  }
  uint32_t mask = 0;
  for (int c = 0; c < rig_.camera_size(); ++c) {
    const CameraImage& im = images[c];
    if (im.raw.empty()) continue;
    mask |= 1u << c;
    const std::string& id = rig_.camera(c).id();
    if (im.raw.channels() == 3) {
      cv::Mat bgr;
      cv::cvtColor(im.raw, bgr, cv::COLOR_RGB2BGR);
      WritePng(FramePath(dir_, id, frame.index), bgr);
    } else {
      WritePng(FramePath(dir_, id, frame.index), im.raw);
    }
    if (labels_ && !im.labels.empty()) WritePng(LabelPath(dir_, id, frame.index), im.labels);
  }
  const Eigen::Vector3d t = frame.T_field_rig.translation();
  const Eigen::Quaterniond q(frame.T_field_rig.linear());
  char row[512];
  std::snprintf(row, sizeof row, "%" PRId64 ",%" PRId64 ",%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f,%u\n", frame.index,
                frame.stamp_ns, t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z(), mask);
  csv_ << row;
  if (!csv_) throw std::runtime_error("cannot write " + dir_ + "/frames.csv");
}

void DatasetWriter::Finish(const truth::Truth& truth) {
  csv_.flush();
  if (!csv_) throw std::runtime_error("cannot write " + dir_ + "/frames.csv");
  std::string text;
  google::protobuf::TextFormat::PrintToString(truth, &text);
  WriteText((fs::path(dir_) / "truth.pbtxt").string(), "# Ground truth (sim/sim.proto, sim/README.md).\n" + text);
}

Dataset ReadDataset(const std::string& dir) {
  Dataset d;
  d.dir = dir;
  d.rig = LoadRig((fs::path(dir) / "rig.pbtxt").string());
  const std::string truth_path = (fs::path(dir) / "truth.pbtxt").string();
  if (fs::exists(truth_path) && !google::protobuf::TextFormat::ParseFromString(ReadText(truth_path), &d.truth)) {
    throw std::runtime_error(truth_path + ": not a valid asparagus.sim.truth.Truth text message");
  }
  const std::string csv_path = (fs::path(dir) / "frames.csv").string();
  std::istringstream csv(ReadText(csv_path));
  std::string line;
  if (!std::getline(csv, line)) throw std::runtime_error(csv_path + ": empty, expected a header line");
  std::map<std::string, int> column;
  {
    std::istringstream header(line);
    std::string name;
    for (int i = 0; std::getline(header, name, ','); ++i) column[name] = i;
  }
  for (const char* need : {"frame_index", "trigger_stamp_ns", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"}) {
    if (!column.count(need)) throw std::runtime_error(csv_path + ": no column '" + need + "'");
  }
  for (int line_no = 2; std::getline(csv, line); ++line_no) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::istringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    auto get = [&](const char* name) -> const std::string& {
      const int i = column.at(name);
      if (i >= static_cast<int>(cells.size())) {
        throw std::runtime_error(csv_path + ":" + std::to_string(line_no) + ": missing column '" + name + "'");
      }
      return cells[i];
    };
    try {
      DatasetRow r;
      r.frame_index = std::stoll(get("frame_index"));
      r.trigger_stamp_ns = std::stoll(get("trigger_stamp_ns"));
      const Eigen::Quaterniond q(std::stod(get("qw")), std::stod(get("qx")), std::stod(get("qy")), std::stod(get("qz")));
      r.T_field_rig.linear() = q.normalized().toRotationMatrix();
      r.T_field_rig.translation() << std::stod(get("x_m")), std::stod(get("y_m")), std::stod(get("z_m"));
      r.delivered_mask = column.count("delivered_mask") ? static_cast<uint32_t>(std::stoul(get("delivered_mask"))) : ~0u;
      d.rows.push_back(r);
    } catch (const std::logic_error& e) {
      throw std::runtime_error(csv_path + ":" + std::to_string(line_no) + ": not a number (" + e.what() + ")");
    }
  }
  return d;
}

cv::Mat ReadFrameImage(const Dataset& d, int camera, int64_t frame_index) {
  const config::Camera& cam = d.rig.camera(camera);
  const std::string path = FramePath(d.dir, cam.id(), frame_index);
  if (!fs::exists(path)) return {};
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw std::runtime_error(path + ": not a readable PNG");
  const int channels = cam.pixel_format() == config::RGB8 ? 3 : 1;
  if (image.cols != static_cast<int>(cam.width_px()) || image.rows != static_cast<int>(cam.height_px()) ||
      image.channels() != channels || image.depth() != CV_8U) {
    throw std::runtime_error(path + ": expected " + std::to_string(cam.width_px()) + "x" + std::to_string(cam.height_px()) +
                             " 8-bit with " + std::to_string(channels) + " channel(s) for camera '" + cam.id() + "'");
  }
  if (channels == 3) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
  return image;
}

cv::Mat ReadLabelImage(const Dataset& d, int camera, int64_t frame_index) {
  const config::Camera& cam = d.rig.camera(camera);
  const std::string path = LabelPath(d.dir, cam.id(), frame_index);
  if (!fs::exists(path)) return {};
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty() || image.type() != CV_16UC1) throw std::runtime_error(path + ": not a 16-bit single-channel PNG");
  return image;
}

}  // namespace asparagus::sim
