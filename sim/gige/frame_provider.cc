#include "sim/gige/frame_provider.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/rig.h"
#include "sim/dataset.h"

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

LoadedDataset LoadDataset(const std::string& dir, int64_t max_frames) {
  const Dataset dataset = ReadDataset(dir);
  std::vector<DatasetRow> rows = dataset.rows;
  if (max_frames > 0 && static_cast<int64_t>(rows.size()) > max_frames) rows.resize(max_frames);
  LoadedDataset out;
  out.rig = dataset.rig;
  std::vector<TimeNs> stamps;
  for (const DatasetRow& r : rows) {
    out.frame_indices.push_back(r.frame_index);
    stamps.push_back(r.trigger_stamp_ns);
  }
  out.frames = std::make_shared<InMemoryFrames>(out.rig.camera_size(), std::move(stamps));
  for (int c = 0; c < out.rig.camera_size(); ++c) {
    for (size_t t = 0; t < rows.size(); ++t) {
      cv::Mat image = ReadFrameImage(dataset, c, rows[t].frame_index);  // empty: a dropped frame
      if (!image.empty()) out.frames->Set(c, static_cast<int64_t>(t), std::move(image));
    }
  }
  return out;
}

}  // namespace asparagus::sim::gige
