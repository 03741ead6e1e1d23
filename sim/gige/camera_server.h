// Simulated GigE Vision cameras: each an Aravis fake camera (arv_gv_fake_camera_new, real GVCP and
// GVSP on its own address) streaming a FrameProvider's frames at the rig's trigger rate, and the
// same through Aravis' in-process "Fake" interface for unit tests.
//
// Trigger instants: the first frame any camera of a server sends is trigger 0 (or, with
// start_together, a trigger shortly after every camera streams); later frames take the trigger
// nearest to (now - first) / period, so cameras that started streaming at different times still
// send the frames of one instant together, like a hardware-triggered rig. Each frame's
// GVSP timestamp is the provider's trigger stamp (ns), so a client recovers the common trigger
// instant exactly; the GVSP frame id is the camera's own counter (1, 2, ...).
// A stream gets every trigger once, in order: when the camera's thread wakes a period or more
// late (Aravis 0.8's fake camera thread can oversleep 100 ms; a loaded machine) it sends the
// triggers it missed, late, waking at half its period (AcquisitionFrameRate reads double
// meanwhile) until it is back on the grid; more than 250 ms behind, it skips to the grid.
// A trigger for which the camera has no frame (dropped, or the dataset ended without --loop) is
// sent with the previous frame id, which an Aravis client discards as a duplicate: the frame never
// arrives, as with a real dropped frame.
#pragma once

#include <arv.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/config/rig.pb.h"
#include "sim/gige/frame_provider.h"

namespace asparagus::sim::gige {

struct CameraSpec {
  // GigE Vision serial (the DeviceID feature; Aravis lists the camera as "Aravis-Fake-<serial>").
  // 1 to 15 characters.
  std::string serial;
  // IPv4 address of a local interface the camera binds its GVCP port (3956) to; one camera per
  // address. 127.0.0.x works once the address is on `lo` (see EnterPrivateLoopback).
  std::string address;
  // Sensor size and the format the frames are in; a client may select a region inside it.
  uint32_t width_px = 0;
  uint32_t height_px = 0;
  config::PixelFormat pixel_format = config::PIXEL_FORMAT_UNSPECIFIED;
};

struct ServerOptions {
  // The common trigger rate, Hz (> 0). Set as the cameras' AcquisitionFrameRate; the trigger
  // instants stay the server's: a client that sets a higher rate gets each trigger once (the
  // wakes between send duplicates, which it discards), one that sets a lower rate skips triggers.
  double rate_hz = 55.0;
  // After the last trigger, start again (stamps keep increasing by one period per trigger).
  bool loop = false;
  // Stamp each frame with the wall-clock (CLOCK_REALTIME) time of its trigger instead of the
  // provider's stamp, as a PTP-synchronised camera does, so that latency from the trigger can be
  // measured; trigger k is stamped FirstTriggerStamp() + k * period.
  bool wall_clock_stamps = false;
  // Trigger 0 waits until every camera of the server streams (a client started acquisition), as
  // a trigger generator switched on once the rig is up, so that every camera sees the bed from its
  // first trigger however long its client took to start. Meanwhile a streaming camera sends black
  // frames stamped 0, as an untriggered camera with no time to give (clients drop them; GigE
  // cannot leave a stream's first frame out here). Past `start_together_timeout_s` after the
  // first camera streamed, trigger 0 comes with the cameras that stream (with a warning).
  bool start_together = false;
  double start_together_timeout_s = 10.0;
  // Lockstep pacing: the cameras are triggered by Release(k) alone, as by a trigger generator
  // that waits for the slowest process (deploy/README.md, "Pacing"): each stream gets trigger k
  // once, within about a millisecond of Release(k) (the cameras run in software-trigger mode), a
  // new stream starting at the newest released trigger. Frames carry the provider's stamps, and
  // there are no laps. rate_hz only sets the cameras' AcquisitionFrameRate.
  bool lockstep = false;
};

struct ServedCameraStats {
  uint64_t frames_sent = 0;
  // Triggers without a frame (provider returned none), not sent.
  uint64_t frames_dropped = 0;
  // Requested pixel format or region that the frames cannot give; not sent.
  uint64_t format_mismatches = 0;
  // A stream's first frame had no frame behind it: sent black (GigE cannot omit it here).
  uint64_t black_frames = 0;
  // Black frames stamped 0 sent while trigger 0 waited for the other cameras (start_together).
  uint64_t untriggered_frames = 0;
  // Triggers taken late because the camera's thread woke a period or more after them (sent, or
  // counted as dropped or past the end like any other), free-running at the server's period only;
  // and triggers never taken: more than 250 ms behind (a paused stream), or late in trigger mode
  // or at a client's own rate, where the camera skips to the grid.
  uint64_t triggers_sent_late = 0;
  uint64_t triggers_skipped = 0;
  int64_t last_trigger = -1;
};

// Maps aravis pixel formats to the rig's; ARV_PIXEL_FORMAT_MONO_8 etc. 0 for unspecified.
ArvPixelFormat ToArvPixelFormat(config::PixelFormat format);
int BytesPerPixel(config::PixelFormat format);

class CameraFeed;
struct TriggerClock;

// Serves the cameras until destroyed. Camera i of the specs sends the provider's camera i.
class CameraServer {
 public:
  // Throws std::invalid_argument for a bad spec and std::runtime_error when a camera cannot be
  // served (address not on a local interface, port taken), naming the camera.
  CameraServer(std::vector<CameraSpec> cameras, std::shared_ptr<FrameProvider> frames,
               ServerOptions options);
  ~CameraServer();
  CameraServer(const CameraServer&) = delete;
  CameraServer& operator=(const CameraServer&) = delete;

  int camera_count() const { return static_cast<int>(feeds_.size()); }
  const CameraSpec& spec(int camera) const;
  // Takes camera `camera` off the network (sockets closed, stream stops), as if unplugged.
  void StopCamera(int camera);
  // Brings it back with its power-on settings; throws like the constructor.
  void StartCamera(int camera);
  bool IsRunning(int camera) const;
  ServedCameraStats Stats(int camera) const;
  // Without loop: every camera that streamed has gone past the last trigger.
  bool Finished() const;
  // The wall-clock stamp of trigger 0 once the first frame was sent (wall_clock_stamps), ns.
  std::optional<TimeNs> FirstTriggerStamp() const;
  // The trigger period, ns.
  TimeNs TriggerPeriod() const;
  // Lockstep: triggers the cameras for `trigger` (0, 1, 2, ... in order).
  void Release(int64_t trigger);
  // Every camera has had a client streaming.
  bool AllStreamed() const;
  // Of the cameras, the ones that have a frame of `trigger` (the others drop it).
  std::vector<bool> Delivers(int64_t trigger) const;

 private:
  std::shared_ptr<FrameProvider> frames_;
  ServerOptions options_;
  std::unique_ptr<TriggerClock> clock_;
  std::vector<std::unique_ptr<CameraFeed>> feeds_;
  std::vector<ArvGvFakeCamera*> cameras_;
  mutable std::mutex mutex_;
};

// One camera through Aravis' in-process "Fake" interface (device "Fake_1", no sockets), fed by
// the provider's camera `camera_index`, for unit tests of Aravis clients. The ArvFakeStream
// delivers every trigger: a dropped frame arrives as a repeat of the previous frame id.
class InProcessCamera {
 public:
  // Throws std::runtime_error when Aravis cannot open the fake device.
  InProcessCamera(CameraSpec spec, std::shared_ptr<FrameProvider> frames, int camera_index,
                  ServerOptions options);
  ~InProcessCamera();
  InProcessCamera(const InProcessCamera&) = delete;
  InProcessCamera& operator=(const InProcessCamera&) = delete;

  // The client's view of the camera (owned by this object): configure, create a stream, start.
  ArvCamera* camera() const { return camera_; }
  ServedCameraStats Stats() const;

 private:
  std::shared_ptr<FrameProvider> frames_;
  std::unique_ptr<TriggerClock> clock_;
  std::unique_ptr<CameraFeed> feed_;
  ArvCamera* camera_ = nullptr;
};

// True when `address` (dotted IPv4) is assigned to a local interface.
bool IsLocalAddress(const std::string& address);

// Moves this process into a network namespace of its own with `lo` up and 127.0.0.1 ..
// 127.0.0.<address_count> on it, so simulated cameras neither collide with other programs on
// the machine nor need the host's network changed. Call before any thread starts (first thing
// in main). Needs CAP_SYS_ADMIN and the `ip` tool; false with *error set otherwise.
bool EnterPrivateLoopback(int address_count, std::string* error);

}  // namespace asparagus::sim::gige
