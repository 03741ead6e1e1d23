#include "sim/dataset_writer.h"

#include <google/protobuf/text_format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace asparagus::sim {
namespace fs = std::filesystem;
namespace {

constexpr const char* kCsvHeader = "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz,delivered_mask";

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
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

}  // namespace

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

}  // namespace asparagus::sim
