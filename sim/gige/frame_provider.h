// Where the simulated GigE Vision cameras get their frames: pre-rendered or pre-loaded images per
// trigger instant, so that the camera threads only copy (per-pixel work there cannot keep 55 Hz).
#pragma once

#include <opencv2/core/mat.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/time.h"

namespace asparagus::sim::gige {

// The frames of a rig for a sequence of trigger instants 0..TriggerCount()-1. Called from the
// camera threads concurrently; implementations are thread-safe and must not block for long.
class FrameProvider {
 public:
  virtual ~FrameProvider() = default;
  // Number of trigger instants, > 0.
  virtual int64_t TriggerCount() const = 0;
  // Common trigger instant of `trigger` (same for every camera), ns; increasing with `trigger`.
  virtual TimeNs TriggerStamp(int64_t trigger) const = 0;
  // The frame of camera `camera` at `trigger` as the camera sends it (CV_8UC1 for BayerRG8 and
  // Mono8, CV_8UC3 in R, G, B order for RGB8), or null when that camera has no frame for it
  // (a dropped frame, or a render that is not ready yet).
  virtual std::shared_ptr<const cv::Mat> Frame(int camera, int64_t trigger) = 0;
};

// Frames held in memory, filled before serving.
class InMemoryFrames : public FrameProvider {
 public:
  // `stamps_ns[t]` is the trigger instant of trigger t; every camera starts with no frames.
  InMemoryFrames(int camera_count, std::vector<TimeNs> stamps_ns);
  // Throws std::invalid_argument on an out-of-range camera or trigger.
  void Set(int camera, int64_t trigger, cv::Mat frame);

  int64_t TriggerCount() const override { return static_cast<int64_t>(stamps_ns_.size()); }
  TimeNs TriggerStamp(int64_t trigger) const override { return stamps_ns_.at(trigger); }
  std::shared_ptr<const cv::Mat> Frame(int camera, int64_t trigger) override;

 private:
  std::vector<TimeNs> stamps_ns_;
  std::vector<std::vector<std::shared_ptr<const cv::Mat>>> frames_;  // [camera][trigger]
};

// Frames produced by a render function on a worker thread, `lookahead` triggers ahead of the one
// last asked for, and kept until the cameras have moved past them. A frame that is not ready when
// asked for is counted as late and not served (the camera drops it), never waited for.
class RenderAheadFrames : public FrameProvider {
 public:
  // Renders camera `camera` at trigger `trigger`; may return an empty Mat for a dropped frame.
  using RenderFn = std::function<cv::Mat(int camera, int64_t trigger)>;
  RenderAheadFrames(int camera_count, int64_t trigger_count, TimeNs period_ns, RenderFn render,
                    int lookahead);
  ~RenderAheadFrames() override;

  int64_t TriggerCount() const override { return trigger_count_; }
  TimeNs TriggerStamp(int64_t trigger) const override { return trigger * period_ns_; }
  std::shared_ptr<const cv::Mat> Frame(int camera, int64_t trigger) override;
  uint64_t late_frames() const { return late_.load(); }
  // Blocks until the first `lookahead` triggers are rendered (call before serving).
  void WaitForLookahead();

 private:
  void Work();

  const int camera_count_;
  const int64_t trigger_count_;
  const TimeNs period_ns_;
  const RenderFn render_;
  const int lookahead_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<int64_t, std::vector<std::shared_ptr<const cv::Mat>>> ready_;  // by trigger
  int64_t wanted_ = 0;       // trigger last asked for
  int64_t next_render_ = 0;  // next trigger to render
  bool stop_ = false;
  std::atomic<uint64_t> late_{0};
  std::thread worker_;
};

// A dataset in the simulator's format (docs/DATASET_FORMAT.md, read by sim::ReadDataset) loaded into memory:
// rig.pbtxt, the rows of frames.csv, and <camera_id>/%06d.png per camera (a missing PNG is a dropped
// frame).
struct LoadedDataset {
  config::Rig rig;
  std::vector<int64_t> frame_indices;  // per trigger, from frames.csv
  std::shared_ptr<InMemoryFrames> frames;
};
// Loads at most `max_frames` triggers (0: all). Throws std::runtime_error naming the file at fault
// (a ConfigError for a missing or malformed rig or frames.csv; an unreadable PNG, or one of the wrong
// size or channel count for the pixel format).
LoadedDataset LoadDataset(const std::string& dir, int64_t max_frames = 0);

}  // namespace asparagus::sim::gige
