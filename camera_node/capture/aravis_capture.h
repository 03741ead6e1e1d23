// Frames from a GenICam camera through Aravis 0.8, with fault detection and reconnection.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <vector>
#include <mutex>
#include <thread>

#include "camera_node/capture/capture.h"

// Aravis's buffer, declared as arv.h does, so that this header does not pull in GLib.
struct _ArvBuffer;
typedef struct _ArvBuffer ArvBuffer;

namespace asparagus::camera {

struct AravisCaptureOptions {
  // No complete frame for this long: the camera is considered gone, closed and reopened.
  TimeNs stall_timeout_ns = kNsPerSecond;
  // Back-off between failed openings: starts here, doubles, stops growing at the max.
  TimeNs reconnect_initial_ns = 100'000'000;
  TimeNs reconnect_max_ns = 5 * kNsPerSecond;
  // Frames waiting for the consumer; beyond it the oldest is discarded (counted as overrun).
  // The rig's AravisSource.frame_queue_frames (1: the newest frame only).
  size_t queue_capacity = 1;
};

// Opens the camera of `camera.aravis()` (by serial, address or both), applies the settings —
// pixel format and region (camera.width_px/height_px, aravis.offset_*_px), exposure, gain, frame
// rate or hardware trigger, packet size, buffer_count buffers — and streams on its own thread.
// Frames carry the camera's timestamp (GVSP, ns) as trigger_stamp_ns and the GVSP frame id.
// A camera that stops sending for stall_timeout, loses control (heartbeat) or vanishes is closed
// and reopened with back-off; a setting the camera refuses is fatal (state kFailed).
class AravisCapture : public FrameSource {
 public:
  // Throws std::invalid_argument when `camera` has no aravis source or neither serial nor address.
  explicit AravisCapture(const config::Camera& camera, AravisCaptureOptions options = {});
  ~AravisCapture() override;
  AravisCapture(const AravisCapture&) = delete;
  AravisCapture& operator=(const AravisCapture&) = delete;

  std::optional<Frame> Next(TimeNs timeout_ns) override;
  CaptureStatus Status() const override;

 private:
  struct Device;
  // The capture thread's state across (re)connections.
  struct Link {
    std::unique_ptr<Device> device;
    bool streamed_before = false;
    TimeNs backoff_ns = 0;
    TimeNs next_attempt_ns = 0;
    TimeNs last_frame_ns = 0;
    TimeNs last_stamp_ns = 0;
    uint64_t underruns_seen = 0;
  };
  void Run();
  // Opens the camera when the back-off allows; false when the capture must end (a setting the
  // camera refuses).
  bool Connect(Link& link);
  // One buffer's frame to the queue, or the reason it is none.
  void TakeBuffer(ArvBuffer* buffer, Link& link);
  void Deliver(Frame frame, Link& link);
  void Fault(const std::string& what, CaptureState next);
  void Retire(std::unique_ptr<Device> device);

  const config::Camera camera_;
  const AravisCaptureOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Frame> queue_;
  CaptureStatus status_;
  bool stop_ = false;
  std::vector<std::thread> retiring_;  // closing dead devices; touched by the capture thread only
  std::thread thread_;
};

}  // namespace asparagus::camera
