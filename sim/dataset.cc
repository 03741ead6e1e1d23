#include "sim/dataset.h"

#include <google/protobuf/text_format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cinttypes>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/config.h"
#include "common/rig.h"

namespace asparagus::sim {
namespace fs = std::filesystem;
namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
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

namespace {

// A whole cell as a number: "12abc" or "" is not one.
template <class T>
bool Parse(const std::string& cell, T* out) {
  std::istringstream in(cell);
  in >> *out;
  return !in.fail() && (in >> std::ws).eof();
}

// The problems of a dataset, each "file[:line]: reason", at most kMaxListed of them listed.
class Problems {
 public:
  void Add(const std::string& where, const std::string& reason) {
    if (count_++ < kMaxListed) text_ += where + ": " + reason + "\n";
  }
  void Throw() const {
    if (count_ == 0) return;
    std::string text = text_;
    if (count_ > kMaxListed) text += "... and " + std::to_string(count_ - kMaxListed) + " more problem(s)\n";
    throw ConfigError(text);
  }
  int count() const { return count_; }

 private:
  static constexpr int kMaxListed = 20;
  std::string text_;
  int count_ = 0;
};

std::vector<DatasetRow> ParseRows(const std::string& text, const std::string& path, int cameras,
                                  Problems& problems) {
  std::vector<DatasetRow> rows;
  std::istringstream csv(text);
  std::string line;
  if (!std::getline(csv, line)) {
    problems.Add(path, "empty, expected a header line");
    return rows;
  }
  std::map<std::string, int> column;
  {
    std::istringstream header(line);
    std::string name;
    for (int i = 0; std::getline(header, name, ','); ++i) column[name] = i;
  }
  bool columns_ok = true;
  for (const char* need : {"frame_index", "trigger_stamp_ns", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"}) {
    if (!column.count(need)) {
      problems.Add(path + ":1", std::string("no column '") + need + "' in the header");
      columns_ok = false;
    }
  }
  if (!columns_ok) return rows;
  for (int line_no = 2; std::getline(csv, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    bool ok = true;
    auto get = [&](const char* name, auto* out) {
      const int i = column.at(name);
      if (i >= static_cast<int>(cells.size())) {
        if (ok) problems.Add(where, std::string("missing column '") + name + "'");
        ok = false;
      } else if (!Parse(cells[i], out)) {
        problems.Add(where, std::string("column '") + name + "': not a number: '" + cells[i] + "'");
        ok = false;
      }
    };
    DatasetRow r;
    double x = 0, y = 0, z = 0, qw = 0, qx = 0, qy = 0, qz = 0;
    get("frame_index", &r.frame_index);
    get("trigger_stamp_ns", &r.trigger_stamp_ns);
    get("x_m", &x), get("y_m", &y), get("z_m", &z);
    get("qw", &qw), get("qx", &qx), get("qy", &qy), get("qz", &qz);
    r.delivered_mask = ~0u;
    if (column.count("delivered_mask")) get("delivered_mask", &r.delivered_mask);
    if (!ok) continue;
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!std::isfinite(x + y + z) || !std::isfinite(q.norm()) || std::abs(q.norm() - 1) > 0.01) {
      problems.Add(where, "the pose is not finite or its quaternion is not of unit length");
      continue;
    }
    if (cameras >= 0 && cameras < 32 && column.count("delivered_mask") && (r.delivered_mask >> cameras) != 0) {
      problems.Add(where, "delivered_mask " + std::to_string(r.delivered_mask) + " names cameras beyond the rig's " +
                              std::to_string(cameras));
    }
    if (r.frame_index < 0) problems.Add(where, "frame_index must be >= 0");
    if (!rows.empty() && r.frame_index <= rows.back().frame_index) problems.Add(where, "frame_index does not increase");
    if (!rows.empty() && r.trigger_stamp_ns <= rows.back().trigger_stamp_ns) {
      problems.Add(where, "trigger_stamp_ns does not increase");
    }
    r.T_field_rig.linear() = q.normalized().toRotationMatrix();
    r.T_field_rig.translation() << x, y, z;
    rows.push_back(r);
  }
  if (rows.empty() && problems.count() == 0) problems.Add(path, "no frames (only a header)");
  return rows;
}

// The first bytes of a file, as many as it has up to `n`.
std::string ReadStart(const std::string& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes(n, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  bytes.resize(static_cast<size_t>(in.gcount()));
  return bytes;
}

void CheckFrames(const Dataset& d, Problems& problems) {
  for (int c = 0; c < d.rig.camera_size(); ++c) {
    const config::Camera& cam = d.rig.camera(c);
    const int colour = cam.pixel_format() == config::RGB8 ? 2 : 0;  // PNG colour types: RGB, grey
    for (const DatasetRow& r : d.rows) {
      if (c < 32 && !((r.delivered_mask >> c) & 1u)) continue;
      const std::string path = FramePath(d.dir, cam.id(), r.frame_index);
      std::optional<PngHeader> png;
      if (!fs::exists(path)) {
        problems.Add(path, "missing: frames.csv delivers frame " + std::to_string(r.frame_index) + " of camera '" +
                               cam.id() + "'");
      } else if (!(png = ReadPngHeader(ReadStart(path, 26)))) {
        problems.Add(path, "not a PNG");
      } else if (png->width_px != cam.width_px() || png->height_px != cam.height_px() || png->bit_depth != 8 ||
                 png->colour_type != colour) {
        problems.Add(path, std::to_string(png->width_px) + "x" + std::to_string(png->height_px) + ", " +
                               std::to_string(png->bit_depth) + "-bit, PNG colour type " +
                               std::to_string(png->colour_type) + "; camera '" + cam.id() + "' of rig.pbtxt needs " +
                               std::to_string(cam.width_px()) + "x" + std::to_string(cam.height_px()) + ", 8-bit, " +
                               (colour == 2 ? "RGB" : "greyscale"));
      }
    }
  }
}

// Whether the camera sees any of the ground region (a 21 x 21 grid of its points).
bool SeesRegion(const config::Camera& camera, const config::GroundRegion& region) {
  const CameraModel model = ToCameraModel(camera);
  const Pose3 T_cam_rig = ToPose(camera.t_rig_cam()).inverse();
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 20; ++j) {
      const Eigen::Vector3d p_rig(region.x_min_m() + (region.x_max_m() - region.x_min_m()) * i / 20.0,
                                  region.y_min_m() + (region.y_max_m() - region.y_min_m()) * j / 20.0, 0);
      const std::optional<Eigen::Vector2d> pixel = model.Project(T_cam_rig * p_rig);
      if (pixel && model.InImage(*pixel)) return true;
    }
  }
  return false;
}

void CheckTruth(const Dataset& d, const std::string& path, Problems& problems) {
  if (d.truth.object_size() == 0) problems.Add(path, "no objects: nothing to score the run against");
  std::set<int64_t> frames;
  for (const auto& f : d.truth.frame()) frames.insert(f.frame_index());
  int missing = 0;
  for (const DatasetRow& r : d.rows) missing += frames.count(r.frame_index) == 0;
  if (missing > 0) {
    problems.Add(path, "no frame entry (the rig's true pose) for " + std::to_string(missing) + " of the " +
                           std::to_string(d.rows.size()) + " frames of frames.csv");
  }
}

// The dataset, its problems collected; rows and truth as far as they could be read.
Dataset Load(const std::string& dir, Problems& problems) {
  Dataset d;
  d.dir = dir;
  d.rig = LoadRig((fs::path(dir) / "rig.pbtxt").string());
  const std::string truth_path = (fs::path(dir) / "truth.pbtxt").string();
  if (fs::exists(truth_path)) {
    try {
      ParseConfig(ReadText(truth_path), truth_path, &d.truth);
    } catch (const ConfigError& e) {
      problems.Add(truth_path, std::string("not a valid asparagus.sim.truth.Truth:\n") + e.what());
    }
  }
  const std::string csv_path = (fs::path(dir) / "frames.csv").string();
  if (!fs::exists(csv_path)) {
    problems.Add(csv_path, "missing");
  } else {
    d.rows = ParseRows(ReadText(csv_path), csv_path, d.rig.camera_size(), problems);
  }
  return d;
}

}  // namespace

std::vector<DatasetRow> ReadFramesCsv(const std::string& dir) {
  const std::string csv_path = (fs::path(dir) / "frames.csv").string();
  if (!fs::exists(csv_path)) throw ConfigError(csv_path + ": missing\n");
  return ParseFramesCsv(ReadText(csv_path), csv_path);
}

std::vector<DatasetRow> ParseFramesCsv(const std::string& text, const std::string& source) {
  Problems problems;
  std::vector<DatasetRow> rows = ParseRows(text, source, -1, problems);
  problems.Throw();
  return rows;
}

std::optional<PngHeader> ReadPngHeader(std::string_view bytes) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 26 || std::memcmp(bytes.data(), kSignature, 8) != 0 || bytes.substr(12, 4) != "IHDR") {
    return std::nullopt;
  }
  const auto* h = reinterpret_cast<const unsigned char*>(bytes.data());
  auto be32 = [&](int at) { return (uint32_t{h[at]} << 24) | (uint32_t{h[at + 1]} << 16) | (uint32_t{h[at + 2]} << 8) | h[at + 3]; };
  PngHeader png;
  png.width_px = be32(16);
  png.height_px = be32(20);
  png.bit_depth = h[24];
  png.colour_type = h[25];
  return png;
}

Dataset ReadDataset(const std::string& dir) {
  Problems problems;
  Dataset d = Load(dir, problems);
  problems.Throw();
  return d;
}

void CheckDataset(const std::string& dir) {
  Problems problems;
  const Dataset d = Load(dir, problems);
  const std::string truth_path = (fs::path(dir) / "truth.pbtxt").string();
  if (!fs::exists(truth_path)) {
    problems.Add(truth_path, "missing: the truth the run is scored against");
  } else {
    CheckTruth(d, truth_path, problems);
  }
  CheckFrames(d, problems);
  const std::string rig_path = (fs::path(dir) / "rig.pbtxt").string();
  for (const config::Camera& cam : d.rig.camera()) {
    if (!SeesRegion(cam, d.rig.ground_region())) {
      problems.Add(rig_path, "camera '" + cam.id() + "' does not see the ground region (check its T_rig_cam and intrinsics)");
    }
  }
  problems.Throw();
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
