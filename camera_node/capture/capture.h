// Capture: where camera_node's frames come from. A GenICam camera through Aravis (AravisCapture),
// a recorded dataset (DatasetReplay) or a recording of frames (RecordingReplay) deliver the same
// asparagus::Frame. This is the
// adaptor layer (devices, files, clock); the camera library itself stays pure.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "common/frame.h"
#include "common/config/rig.pb.h"
#include "common/time.h"

namespace asparagus::camera {

enum class CaptureState {
  kConnecting,    // never streamed yet, trying to open the camera
  kStreaming,     // frames arrive
  kReconnecting,  // the camera stopped answering or vanished; retrying with back-off
  kFinished,      // a dataset or recording replay delivered its last frame
  kFailed,        // a setting the camera refuses, or a broken dataset or recording: not retried
};
const char* ToString(CaptureState state);

// Counters since the source was created; for diagnostics.
struct CaptureStatus {
  CaptureState state = CaptureState::kConnecting;
  uint64_t frames = 0;              // delivered to the consumer's queue
  uint64_t incomplete_buffers = 0;  // Aravis buffers with missing packets, timeouts, errors
  uint64_t dropped_frames = 0;      // trigger periods without a frame (gaps in the stamps)
  uint64_t unstamped_frames = 0;    // frames stamped 0 (an untriggered camera): no instant, dropped
  uint64_t underruns = 0;           // Aravis had no free buffer for a frame
  uint64_t overruns = 0;            // frames discarded because the consumer lagged
  uint64_t reconnects = 0;          // successful re-openings after a fault
  uint64_t faults = 0;              // stalls, lost control, failed openings
  std::string last_error;           // the latest fault, naming the camera
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame, waiting at most `timeout_ns`. nullopt on timeout, at the end of a dataset
  // (state kFinished) or after a fatal error (state kFailed); Status() says which.
  virtual std::optional<Frame> Next(TimeNs timeout_ns) = 0;
  virtual CaptureStatus Status() const = 0;
  // Lockstep pacing of a recorded source: the trigger stamped `stamp_ns` was announced
  // (rt/asparagus/triggers), so its frame may go out. A camera's own trigger paces the others:
  // they ignore it.
  virtual void Release(TimeNs stamp_ns) { (void)stamp_ns; }
  // Whether Next waits for Release (a recording in lockstep pacing).
  virtual bool PacedByRelease() const { return false; }
};

// Opens the source that `camera` names (its aravis, dataset or recording field). A dataset or
// recording path is relative to `config_dir` (the rig file's folder). `lockstep`: a recording's
// frames wait for Release. Throws std::invalid_argument for a camera without a source and
// std::runtime_error for an unreadable dataset; a camera that is not there yet is not an error
// (the source keeps trying), nor is a bad recording (the source's state is kFailed).
std::unique_ptr<FrameSource> OpenFrameSource(const config::Camera& camera, const std::string& config_dir,
                                             bool lockstep = false);

}  // namespace asparagus::camera
