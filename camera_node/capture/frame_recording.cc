#include "camera_node/capture/frame_recording.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "common/frame_decode.h"
#include "common/frame_msgs.h"
#include "common/log.h"
#include "idl/idl_schemas.h"
#include "recording/file_io.h"

namespace asparagus::camera {

namespace mcap = recording::mcap;

namespace {

constexpr uint64_t kMessageOverheadBytes = 128;  // the message's fields besides its pixels, about

recording::TopicToRecord FrameTopic(const std::string& camera_id) {
  recording::TopicToRecord t;
  t.topic = FrameChannelTopic(camera_id);
  t.schema_name = kCameraFrameIdlType;
  t.schema_text = idl::IdlSchemas().at(kCameraFrameIdlType);
  t.metadata = {{"dds_type", kCameraFrameDdsType}, {"camera_id", camera_id}};
  return t;
}

recording::RecorderOptions RecorderOptionsOf(const FrameRecorderOptions& o) {
  recording::RecorderOptions r;
  r.writer.compression = o.compression;
  r.writer.chunk_size_bytes = o.chunk_size_bytes;
  r.queue_limit_bytes = o.queue_limit_bytes;
  r.writer_nice = o.writer_nice;
  return r;
}

std::string FormatName(const config::Camera& camera) {
  return std::to_string(camera.width_px()) + "x" + std::to_string(camera.height_px()) + " " +
         config::PixelFormat_Name(camera.pixel_format());
}

}  // namespace

std::string FrameChannelTopic(const std::string& camera_id) { return "camera_frames/" + camera_id; }

FrameRecorder::FrameRecorder(const std::string& camera_id, FrameRecorderOptions options, recording::SinkFactory open_file)
    : camera_id_(camera_id),
      recorder_(std::make_unique<recording::Recorder>(RecorderOptionsOf(options), std::move(open_file))),
      topic_(recorder_->AddTopic(FrameTopic(camera_id))) {}

FrameRecorder::FrameRecorder(const std::string& camera_id, FrameRecorderOptions options, const std::string& path)
    : FrameRecorder(camera_id, options, [path](int) { return std::make_unique<recording::FileSink>(path); }) {}

std::string FrameRecorder::FreePath(const std::string& path) {
  bool split = false;
  const int first = recording::FirstFreeIndex(path, &split, [](const std::string& f) { return std::filesystem::exists(f); });
  return recording::SplitFileName(path, split, first);
}

FrameRecorder::~FrameRecorder() { Stop(); }

bool FrameRecorder::Record(const Frame& frame) {
  try {
    CheckFrame(frame);
  } catch (const std::invalid_argument&) {
    ++refused_;
    return false;
  }
  recording::RecordedSample s;
  s.topic = topic_;
  s.writer_sequence = ++sequence_;
  s.log_time_ns = s.publish_time_ns = frame.trigger_stamp_ns;
  s.deferred_bytes = frame.raw.total() * frame.raw.elemSize() + kMessageOverheadBytes;
  s.serialize = [frame](std::vector<uint8_t>* bytes) { SerializeFrame(frame, bytes); };
  return recorder_->Offer(std::move(s));
}

void FrameRecorder::Tick(TimeNs newest_stamp_ns) { recorder_->Tick(newest_stamp_ns); }

void FrameRecorder::Stop() { recorder_->Stop(); }

FrameRecordingStats FrameRecorder::Stats() const {
  const recording::RecorderStats s = recorder_->Stats();
  FrameRecordingStats f;
  f.recorded = s.topics.at(0).written;
  f.dropped = s.topics.at(0).dropped + refused_.load();
  f.bytes_written = s.bytes_written;
  f.error = recorder_->Error();
  return f;
}

uint16_t FindFrameChannel(const mcap::Summary& summary, const std::string& camera_id) {
  const std::string topic = FrameChannelTopic(camera_id);
  std::string others;
  for (const auto& [id, channel] : summary.channels) {
    if (channel.topic != topic) {
      others += (others.empty() ? "" : ", ") + channel.topic;
      continue;
    }
    const auto schema = summary.schemas.find(channel.schema_id);
    if (schema == summary.schemas.end() || schema->second.name != kCameraFrameIdlType ||
        schema->second.encoding != "omgidl" || channel.message_encoding != "cdr") {
      throw std::runtime_error("channel " + topic + " is not " + kCameraFrameIdlType + " in cdr (schema '" +
                               (schema == summary.schemas.end() ? std::string() : schema->second.name) +
                               "', encoding '" + channel.message_encoding + "')");
    }
    return id;
  }
  throw std::runtime_error("no channel " + topic + " (camera " + camera_id + "'s frames); it has: " +
                           (others.empty() ? std::string("no channel") : others));
}

Frame DecodeRecordedFrame(const config::Camera& camera, const uint8_t* data, size_t size) {
  Frame f = DeserializeFrame(data, size);
  const std::string what = "frame " + std::to_string(f.frame_index) + " (trigger " + std::to_string(f.trigger_stamp_ns) + " ns)";
  if (f.camera_id != camera.id()) {
    throw std::invalid_argument(what + " is camera '" + f.camera_id + "''s, not '" + camera.id() + "''s");
  }
  if (f.pixel_format != camera.pixel_format() || f.raw.cols != static_cast<int>(camera.width_px()) ||
      f.raw.rows != static_cast<int>(camera.height_px())) {
    throw std::invalid_argument(what + " is " + std::to_string(f.raw.cols) + "x" + std::to_string(f.raw.rows) + " " +
                                config::PixelFormat_Name(f.pixel_format) + "; camera " + camera.id() + " is configured " +
                                FormatName(camera));
  }
  return f;
}

RecordingReplay::RecordingReplay(const config::Camera& camera, std::string name, std::unique_ptr<mcap::ByteSource> source,
                                 bool realtime, bool lockstep)
    : camera_(camera), name_(std::move(name)), realtime_(realtime), lockstep_(lockstep), source_(std::move(source)) {
  Open();
}

RecordingReplay::RecordingReplay(const config::Camera& camera, const std::string& path, bool realtime, bool lockstep)
    : camera_(camera), name_(path), realtime_(realtime), lockstep_(lockstep) {
  try {
    source_ = std::make_unique<recording::FileSource>(path);
  } catch (const std::exception& e) {
    Fail(e.what());
    return;
  }
  Open();
}

mcap::Summary RecordingReplay::ReadOrRecoverSummary() {
  try {
    return mcap::ReadSummary(*source_);
  } catch (const mcap::FormatError& incomplete) {
    // Cut short (a camera node killed, a full disk): its complete chunks are frames recorded.
    std::optional<mcap::FormatError> stopped;
    mcap::Summary summary = mcap::RecoverSummary(*source_, &stopped);
    if (summary.chunks.empty()) throw incomplete;
    const std::string note = "cut short (" + std::string(stopped ? stopped->what() : incomplete.what()) +
                             "): replaying its " + std::to_string(summary.chunks.size()) + " complete chunks";
    LogWarn("capture", name_, ": ", note);
    std::lock_guard<std::mutex> lock(mutex_);
    status_.last_error = name_ + ": " + note;
    return summary;
  }
}

void RecordingReplay::Open() {
  try {
    summary_ = ReadOrRecoverSummary();
    channel_ = FindFrameChannel(summary_, camera_.id());
    chunks_ = std::move(summary_.chunks);  // summary_ is then handed one chunk at a time
    summary_.chunks.clear();
    status_.state = CaptureState::kStreaming;
  } catch (const std::exception& e) {
    Fail(e.what());
  }
}

void RecordingReplay::Fail(const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_.state = CaptureState::kFailed;
  ++status_.faults;
  status_.last_error = reason.rfind(name_, 0) == 0 ? reason : name_ + ": " + reason;
}

CaptureStatus RecordingReplay::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void RecordingReplay::Release(TimeNs stamp_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!released_ns_ || stamp_ns > *released_ns_) released_ns_ = stamp_ns;
  released_changed_.notify_all();
}

bool RecordingReplay::ReadChunk() {
  while (pending_.empty() && next_chunk_ < chunks_.size()) {
    summary_.chunks.assign(1, chunks_[next_chunk_++]);
    mcap::MessageQuery query;
    query.channels = {channel_};
    mcap::ReadMessages(*source_, summary_, query, [&](const mcap::Message& m) {
      pending_.push_back({static_cast<TimeNs>(m.log_time_ns), std::vector<uint8_t>(m.data, m.data + m.size)});
      return true;
    });
  }
  return !pending_.empty();
}

// Whether the frame stamped `stamp_ns` may go out, waiting at most `timeout_ns` for it.
bool RecordingReplay::WaitUntilDue(TimeNs stamp_ns, TimeNs timeout_ns) {
  if (lockstep_) {
    std::unique_lock<std::mutex> lock(mutex_);
    return released_changed_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                                       [&] { return released_ns_ && *released_ns_ >= stamp_ns; });
  }
  if (!realtime_) return true;
  const TimeNs now = MonotonicNow();
  if (start_ns_ < 0) start_ns_ = now, first_stamp_ns_ = stamp_ns;
  const TimeNs due = start_ns_ + (stamp_ns - first_stamp_ns_);
  if (due > now + timeout_ns) {
    std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
    return false;
  }
  if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
  return true;
}

std::optional<Frame> RecordingReplay::Next(TimeNs timeout_ns) {
  if (Status().state != CaptureState::kStreaming) return std::nullopt;
  try {
    if (!ReadChunk()) {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.state = CaptureState::kFinished;
      return std::nullopt;
    }
    if (!WaitUntilDue(pending_.front().stamp_ns, timeout_ns)) return std::nullopt;
    Frame frame = DecodeRecordedFrame(camera_, pending_.front().bytes.data(), pending_.front().bytes.size());
    pending_.pop_front();
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.frames;
    return frame;
  } catch (const std::exception& e) {
    Fail(e.what());
    return std::nullopt;
  }
}

}  // namespace asparagus::camera
