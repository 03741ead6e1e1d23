// A camera's raw frames recorded to MCAP (FrameRecorder), and such a recording as a frame source
// (RecordingReplay). One channel per camera, `camera_frames/<camera id>`, schema
// asparagus_msgs::msg::CameraFrame (omgidl, the IDL of idl/ as the recorder writes it), message
// encoding cdr (common/frame_msgs.h); log and publish time the frame's trigger stamp, sequence its
// place in the recording (1, 2, ...). Written by recording/'s Recorder: chunked, indexed, with a
// summary, compressed as the recorder's options allow.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "camera_node/capture/capture.h"
#include "recording/mcap.h"
#include "recording/recorder.h"

namespace asparagus::camera {

// The channel of a camera's frames: "camera_frames/<camera_id>".
std::string FrameChannelTopic(const std::string& camera_id);

struct FrameRecorderOptions {
  recording::mcap::Compression compression = recording::mcap::Compression::kLz4;
  uint64_t chunk_size_bytes = 4 << 20;
  // Frames waiting for the writing thread beyond this many bytes are dropped (and counted).
  uint64_t queue_limit_bytes = uint64_t{256} << 20;
  // The writing thread's nice value (recording::RecorderOptions::writer_nice).
  int writer_nice = 10;
};

struct FrameRecordingStats {
  uint64_t recorded = 0;  // frames written (complete chunks or the open one)
  uint64_t dropped = 0;   // frames not recorded: queue full, a frame CheckFrame refuses, or after an error
  uint64_t bytes_written = 0;
  // The write error that stopped the recording (the file then ends with its last complete chunk
  // and, where it fits, its summary); nullopt while it records.
  std::optional<std::string> error;
};

// Records one camera's frames. The frame thread only queues a reference to the frame's pixels
// (cv::Mat shares them: the caller must not write into them afterwards); the writing thread
// serializes and writes them.
class FrameRecorder {
 public:
  // Opens the recording through `open_file` (recording::SinkFactory; a failure throws here) and
  // writes its schema and channel.
  FrameRecorder(const std::string& camera_id, FrameRecorderOptions options, recording::SinkFactory open_file);
  // The same into the file `path` (created or emptied; throws std::runtime_error naming it).
  FrameRecorder(const std::string& camera_id, FrameRecorderOptions options, const std::string& path);
  // The file a frame recording at `path` goes to: `path`, or past the files there
  // (recording::FirstFreeIndex: a camera node restarted after a crash keeps what it recorded).
  static std::string FreePath(const std::string& path);
  // Stop().
  ~FrameRecorder();

  // Queues the frame; false when it was dropped (counted).
  bool Record(const Frame& frame);
  // Writes the open chunk when its first frame is 1 s older than `newest_stamp_ns` (trigger clock).
  void Tick(TimeNs newest_stamp_ns);
  // Writes what is queued and ends the file. Idempotent.
  void Stop();
  FrameRecordingStats Stats() const;

 private:
  std::string camera_id_;
  std::unique_ptr<recording::Recorder> recorder_;
  int topic_ = -1;
  uint64_t sequence_ = 0;
  std::atomic<uint64_t> refused_{0};
};

// The channel of `camera_id`'s frames in a recording's summary; throws std::runtime_error naming
// the reason when it has none or its schema or encoding is not CameraFrame's (a foreign file).
uint16_t FindFrameChannel(const recording::mcap::Summary& summary, const std::string& camera_id);

// A recorded frame's bytes as the frame of `camera`; throws std::invalid_argument naming what is
// wrong: bytes that are not a CameraFrame, another camera's frame, or a size or pixel format
// that is not the camera's configuration.
Frame DecodeRecordedFrame(const config::Camera& camera, const uint8_t* data, size_t size);

// Replays the frames of `camera` from a recording, each with its recorded trigger stamp and frame
// index. Pacing: `realtime`, frame i is handed out (stamp_i - stamp_0) after the first (as
// DatasetReplay); `lockstep`, a frame goes out only once Release has been called with its stamp
// or a later one (the trigger source announced that trigger); neither: as fast as Next is called.
// A file cut short (its writer killed, a full disk) gives the frames of its complete chunks, and
// last_error says so. A file that is not MCAP, cut short before its first chunk, corrupt (at
// opening or at a chunk), without this camera's channel, or a frame DecodeRecordedFrame refuses
// makes the state kFailed, with last_error naming the file, the offset where known, and the
// reason. Never throws.
class RecordingReplay : public FrameSource {
 public:
  RecordingReplay(const config::Camera& camera, std::string name, std::unique_ptr<recording::mcap::ByteSource> source,
                  bool realtime, bool lockstep);
  // Opens the file `path` (its name in errors).
  RecordingReplay(const config::Camera& camera, const std::string& path, bool realtime, bool lockstep);

  std::optional<Frame> Next(TimeNs timeout_ns) override;
  CaptureStatus Status() const override;
  // Lockstep: frames stamped up to `stamp_ns` may go out. Thread-safe.
  void Release(TimeNs stamp_ns) override;
  bool PacedByRelease() const override { return lockstep_; }

 private:
  struct Recorded {
    TimeNs stamp_ns;
    std::vector<uint8_t> bytes;
  };
  void Open();
  // The file's summary, or for a file cut short that of its complete chunks (said in last_error).
  recording::mcap::Summary ReadOrRecoverSummary();
  void Fail(const std::string& reason);
  // Reads the next chunk's frames of the channel into pending_; false at the end.
  bool ReadChunk();
  bool WaitUntilDue(TimeNs stamp_ns, TimeNs timeout_ns);

  const config::Camera camera_;
  const std::string name_;
  const bool realtime_, lockstep_;
  std::unique_ptr<recording::mcap::ByteSource> source_;
  recording::mcap::Summary summary_;            // its chunks: the one being read
  std::vector<recording::mcap::ChunkIndex> chunks_;  // every chunk, in file order
  uint16_t channel_ = 0;
  size_t next_chunk_ = 0;
  std::deque<Recorded> pending_;
  TimeNs first_stamp_ns_ = -1, start_ns_ = -1;

  mutable std::mutex mutex_;
  std::condition_variable released_changed_;
  std::optional<TimeNs> released_ns_;
  CaptureStatus status_;
};

}  // namespace asparagus::camera
