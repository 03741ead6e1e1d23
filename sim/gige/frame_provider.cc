#include "sim/gige/frame_provider.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"

namespace asparagus::sim::gige {

InMemoryFrames::InMemoryFrames(int camera_count, std::vector<TimeNs> stamps_ns)
    : stamps_ns_(std::move(stamps_ns)),
      frames_(camera_count, std::vector<std::shared_ptr<const cv::Mat>>(stamps_ns_.size())) {
  if (stamps_ns_.empty()) throw std::invalid_argument("InMemoryFrames: no trigger instants");
}

void InMemoryFrames::Set(int camera, int64_t trigger, cv::Mat frame) {
  if (camera < 0 || camera >= static_cast<int>(frames_.size()) || trigger < 0 ||
      trigger >= TriggerCount()) {
    throw std::invalid_argument("InMemoryFrames::Set: camera " + std::to_string(camera) +
                                " or trigger " + std::to_string(trigger) + " out of range");
  }
  frames_[camera][trigger] = std::make_shared<const cv::Mat>(std::move(frame));
}

std::shared_ptr<const cv::Mat> InMemoryFrames::Frame(int camera, int64_t trigger) {
  if (camera < 0 || camera >= static_cast<int>(frames_.size()) || trigger < 0 ||
      trigger >= TriggerCount()) {
    return nullptr;
  }
  return frames_[camera][trigger];
}

RenderAheadFrames::RenderAheadFrames(int camera_count, int64_t trigger_count, TimeNs period_ns,
                                     RenderFn render, int lookahead)
    : camera_count_(camera_count),
      trigger_count_(trigger_count),
      period_ns_(period_ns),
      render_(std::move(render)),
      lookahead_(lookahead < 1 ? 1 : lookahead),
      worker_([this] { Work(); }) {}

RenderAheadFrames::~RenderAheadFrames() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  worker_.join();
}

std::shared_ptr<const cv::Mat> RenderAheadFrames::Frame(int camera, int64_t trigger) {
  std::shared_ptr<const cv::Mat> frame;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (trigger > wanted_) wanted_ = trigger;
    auto it = ready_.find(trigger);
    if (it == ready_.end() || camera < 0 || camera >= camera_count_) {
      ++late_;
    } else {
      frame = it->second[camera];
    }
  }
  changed_.notify_all();
  return frame;
}

void RenderAheadFrames::WaitForLookahead() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] {
    return stop_ || next_render_ >= std::min<int64_t>(lookahead_, trigger_count_);
  });
}

void RenderAheadFrames::Work() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    // Keep one trigger behind the newest request for cameras that lag by a period.
    while (!ready_.empty() && ready_.begin()->first < wanted_ - 1) ready_.erase(ready_.begin());
    if (next_render_ < wanted_) next_render_ = wanted_;  // fell behind: skip, those are late
    if (next_render_ >= trigger_count_ || next_render_ >= wanted_ + lookahead_) {
      changed_.wait(lock);
      continue;
    }
    const int64_t trigger = next_render_;
    lock.unlock();
    std::vector<std::shared_ptr<const cv::Mat>> frames(camera_count_);
    for (int c = 0; c < camera_count_; ++c) {
      cv::Mat image = render_(c, trigger);
      if (!image.empty()) frames[c] = std::make_shared<const cv::Mat>(std::move(image));
    }
    lock.lock();
    ready_[trigger] = std::move(frames);
    next_render_ = trigger + 1;
    changed_.notify_all();
  }
}

std::vector<TriggerRow> ReadFramesCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open frames.csv");
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty, expected a header line");
  int index_col = -1, stamp_col = -1;
  {
    std::stringstream header(line);
    std::string name;
    for (int col = 0; std::getline(header, name, ','); ++col) {
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      if (name == "frame_index") index_col = col;
      if (name == "trigger_stamp_ns") stamp_col = col;
    }
  }
  if (index_col < 0 || stamp_col < 0) {
    throw std::runtime_error(path + ": header lacks frame_index or trigger_stamp_ns: " + line);
  }
  std::vector<TriggerRow> rows;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty() || line == "\r") continue;
    std::stringstream row(line);
    std::string cell;
    bool have_index = false, have_stamp = false;
    TriggerRow r{};
    for (int col = 0; std::getline(row, cell, ','); ++col) {
      try {
        if (col == index_col) r.frame_index = std::stoll(cell), have_index = true;
        if (col == stamp_col) r.trigger_stamp_ns = std::stoll(cell), have_stamp = true;
      } catch (const std::exception&) {
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": not an integer: '" +
                                 cell + "'");
      }
    }
    if (!have_index || !have_stamp) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": too few columns");
    }
    if (!rows.empty() && r.trigger_stamp_ns <= rows.back().trigger_stamp_ns) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) +
                               ": trigger_stamp_ns does not increase");
    }
    rows.push_back(r);
  }
  if (rows.empty()) throw std::runtime_error(path + ": no frames");
  return rows;
}

namespace {

std::string FramePath(const std::string& dir, const std::string& camera_id, int64_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(index));
  return dir + "/" + camera_id + "/" + name;
}

}  // namespace

LoadedDataset LoadDataset(const std::string& dir, int64_t max_frames) {
  LoadedDataset out;
  out.rig = LoadRig(dir + "/rig.pbtxt");
  std::vector<TriggerRow> rows = ReadFramesCsv(dir + "/frames.csv");
  if (max_frames > 0 && static_cast<int64_t>(rows.size()) > max_frames) rows.resize(max_frames);
  std::vector<TimeNs> stamps;
  for (const TriggerRow& r : rows) {
    out.frame_indices.push_back(r.frame_index);
    stamps.push_back(r.trigger_stamp_ns);
  }
  out.frames = std::make_shared<InMemoryFrames>(out.rig.camera_size(), std::move(stamps));
  for (int c = 0; c < out.rig.camera_size(); ++c) {
    const config::Camera& camera = out.rig.camera(c);
    const int channels = camera.pixel_format() == config::RGB8 ? 3 : 1;
    for (size_t t = 0; t < rows.size(); ++t) {
      const std::string path = FramePath(dir, camera.id(), rows[t].frame_index);
      std::ifstream probe(path);
      if (!probe) continue;  // a dropped frame
      cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
      if (image.empty()) throw std::runtime_error(path + ": not a readable image");
      if (image.depth() != CV_8U || image.channels() != channels ||
          image.cols != static_cast<int>(camera.width_px()) ||
          image.rows != static_cast<int>(camera.height_px())) {
        throw std::runtime_error(path + ": expected " + std::to_string(camera.width_px()) + "x" +
                                 std::to_string(camera.height_px()) + " 8-bit with " +
                                 std::to_string(channels) + " channel(s) for " +
                                 config::PixelFormat_Name(camera.pixel_format()) + ", got " +
                                 std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                 " with " + std::to_string(image.channels()) + " channel(s)");
      }
      if (channels == 3) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);  // PNG via OpenCV is BGR
      out.frames->Set(c, static_cast<int64_t>(t), std::move(image));
    }
  }
  return out;
}

}  // namespace asparagus::sim::gige
