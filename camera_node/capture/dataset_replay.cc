#include "camera_node/capture/dataset_replay.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <stdexcept>
#include <thread>

#include "camera_node/capture/aravis_capture.h"
#include "camera_node/capture/frame_recording.h"
#include "sim/dataset.h"

namespace asparagus::camera {

DatasetReplay::DatasetReplay(const config::Camera& camera, const std::string& dir, bool realtime)
    : camera_(camera), realtime_(realtime) {
  for (const sim::DatasetRow& r : sim::ReadFramesCsv(dir)) {
    Row row{r.frame_index, r.trigger_stamp_ns, sim::FramePath(dir, camera.id(), r.frame_index)};
    if (!std::ifstream(row.png)) row.png.clear();
    rows_.push_back(std::move(row));
  }
  status_.state = CaptureState::kStreaming;
}

std::optional<Frame> DatasetReplay::Next(TimeNs timeout_ns) {
  while (status_.state == CaptureState::kStreaming) {
    if (next_ >= rows_.size()) {
      status_.state = CaptureState::kFinished;
      break;
    }
    const Row& row = rows_[next_];
    if (row.png.empty()) {
      ++status_.dropped_frames;
      ++next_;
      continue;
    }
    if (realtime_) {
      const TimeNs now = MonotonicNow();
      if (start_ns_ < 0) start_ns_ = now;
      const TimeNs due = start_ns_ + (row.trigger_stamp_ns - rows_.front().trigger_stamp_ns);
      if (due > now + timeout_ns) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
        return std::nullopt;
      }
      if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
    }
    cv::Mat image = cv::imread(row.png, cv::IMREAD_UNCHANGED);
    const int channels = camera_.pixel_format() == config::RGB8 ? 3 : 1;
    if (image.empty() || image.depth() != CV_8U || image.channels() != channels ||
        image.cols != static_cast<int>(camera_.width_px()) ||
        image.rows != static_cast<int>(camera_.height_px())) {
      status_.state = CaptureState::kFailed;
      ++status_.faults;
      status_.last_error =
          row.png + ": " +
          (image.empty() ? std::string("not a readable image")
                         : "is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                               " with " + std::to_string(image.channels()) +
                               " channel(s); camera " + camera_.id() + " expects " +
                               std::to_string(camera_.width_px()) + "x" +
                               std::to_string(camera_.height_px()) + " " +
                               config::PixelFormat_Name(camera_.pixel_format()));
      return std::nullopt;
    }
    if (channels == 3) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);  // OpenCV reads BGR
    Frame frame;
    frame.camera_id = camera_.id();
    frame.trigger_stamp_ns = row.trigger_stamp_ns;
    frame.frame_index = static_cast<uint64_t>(row.frame_index);
    frame.pixel_format = camera_.pixel_format();
    frame.raw = std::move(image);
    ++status_.frames;
    ++next_;
    return frame;
  }
  return std::nullopt;
}

std::unique_ptr<FrameSource> OpenFrameSource(const config::Camera& camera, const std::string& config_dir,
                                             bool lockstep) {
  auto resolve = [&](const std::string& path) { return !path.empty() && path[0] == '/' ? path : config_dir + "/" + path; };
  if (camera.has_aravis()) {
    AravisCaptureOptions options;
    options.stall_timeout_ns = FromSeconds(camera.aravis().stall_timeout_s());
    options.queue_capacity = camera.aravis().frame_queue_frames();
    return std::make_unique<AravisCapture>(camera, options);
  }
  if (camera.has_dataset()) {
    return std::make_unique<DatasetReplay>(camera, resolve(camera.dataset().path()), camera.dataset().realtime());
  }
  if (camera.has_recording()) {
    return std::make_unique<RecordingReplay>(camera, resolve(camera.recording().path()),
                                             camera.recording().realtime() && !lockstep, lockstep);
  }
  throw std::invalid_argument("camera " + camera.id() + ": no source (aravis, dataset or recording)");
}

}  // namespace asparagus::camera
