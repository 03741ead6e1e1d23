#include "camera_node/capture/aravis_capture.h"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "common/frame_decode.h"
#include "common/gige_stream.h"
#include "common/log.h"

namespace asparagus::camera {
namespace {

// A setting the camera refuses: retrying will not help.
struct SettingError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

config::PixelFormat FromArv(ArvPixelFormat format) {
  switch (format) {
    case ARV_PIXEL_FORMAT_BAYER_RG_8: return config::BAYER_RG8;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED: return config::RGB8;
    case ARV_PIXEL_FORMAT_MONO_8: return config::MONO8;
    default: return config::PIXEL_FORMAT_UNSPECIFIED;
  }
}

ArvPixelFormat ToArv(config::PixelFormat format) {
  switch (format) {
    case config::BAYER_RG8: return ARV_PIXEL_FORMAT_BAYER_RG_8;
    case config::RGB8: return ARV_PIXEL_FORMAT_RGB_8_PACKED;
    case config::MONO8: return ARV_PIXEL_FORMAT_MONO_8;
    default: return 0;
  }
}

std::string Describe(const config::AravisSource& s) {
  std::string d;
  if (s.has_serial()) d += "serial " + s.serial();
  if (s.has_address()) d += (d.empty() ? "" : ", ") + std::string("address ") + s.address();
  return d;
}

// Throws `Error` with `what` and the GError's message when `error` is set.
template <class Error>
void Check(GError*& error, const std::string& what) {
  if (error == nullptr) return;
  const std::string message = what + ": " + error->message;
  g_clear_error(&error);
  throw Error(message);
}

}  // namespace

const char* ToString(CaptureState state) {
  switch (state) {
    case CaptureState::kConnecting: return "connecting";
    case CaptureState::kStreaming: return "streaming";
    case CaptureState::kReconnecting: return "reconnecting";
    case CaptureState::kFinished: return "finished";
    case CaptureState::kFailed: return "failed";
  }
  return "?";
}

// One opened camera with its stream; closing it (destructor) is safe when the camera has vanished.
struct AravisCapture::Device {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong control_lost_handler = 0;
  std::atomic<bool> control_lost{false};
  TimeNs period_ns = 0;  // expected trigger period, 0 when unknown

  ~Device() {
    if (camera != nullptr) {
      GError* error = nullptr;
      arv_camera_stop_acquisition(camera, &error);
      g_clear_error(&error);
    }
    if (stream != nullptr) g_object_unref(stream);
    if (camera != nullptr) {
      if (control_lost_handler != 0) {
        g_signal_handler_disconnect(arv_camera_get_device(camera), control_lost_handler);
      }
      g_object_unref(camera);
    }
  }

  static void OnControlLost(ArvDevice*, gpointer self) {
    static_cast<Device*>(self)->control_lost = true;
  }

  // Finds the camera's Aravis device id: by address directly, by serial through discovery.
  static std::string Find(const config::AravisSource& source) {
    if (!source.has_serial()) return source.address();
    arv_update_device_list();
    const unsigned n = arv_get_n_devices();
    for (unsigned i = 0; i < n; ++i) {
      const char* serial = arv_get_device_serial_nbr(i);
      const char* address = arv_get_device_address(i);
      if (serial == nullptr || source.serial() != serial) continue;
      if (source.has_address() && (address == nullptr || source.address() != address)) {
        throw std::runtime_error("camera with serial " + source.serial() + " is at " +
                                 (address ? address : "?") + ", not at " + source.address());
      }
      return arv_get_device_id(i);
    }
    throw std::runtime_error("no camera with serial " + source.serial() + " among " +
                             std::to_string(n) + " discovered");
  }

  void Open(const config::Camera& cfg) {
    const config::AravisSource& src = cfg.aravis();
    const std::string id = Find(src);
    GError* error = nullptr;
    camera = arv_camera_new(id.c_str(), &error);
    Check<std::runtime_error>(error, "cannot open camera " + id);
    control_lost_handler = g_signal_connect(arv_camera_get_device(camera), "control-lost",
                                            G_CALLBACK(&Device::OnControlLost), this);
    // A controller that died (a node killed) leaves the acquisition running: a camera locks its
    // settings while it streams, and Aravis' fake camera keeps sending to the dead stream until
    // the acquisition stops. Cameras that are not streaming ignore the stop.
    arv_camera_stop_acquisition(camera, &error);
    g_clear_error(&error);

    const ArvPixelFormat format = ToArv(cfg.pixel_format());
    arv_camera_set_pixel_format(camera, format, &error);
    Check<SettingError>(error, "pixel format " + config::PixelFormat_Name(cfg.pixel_format()));
    arv_camera_set_region(camera, static_cast<gint>(src.offset_x_px()),
                          static_cast<gint>(src.offset_y_px()), static_cast<gint>(cfg.width_px()),
                          static_cast<gint>(cfg.height_px()), &error);
    Check<SettingError>(error, "region");
    gint x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(camera, &x, &y, &w, &h, &error);
    Check<std::runtime_error>(error, "reading the region back");
    if (w != static_cast<gint>(cfg.width_px()) || h != static_cast<gint>(cfg.height_px()) ||
        x != static_cast<gint>(src.offset_x_px()) || y != static_cast<gint>(src.offset_y_px())) {
      throw SettingError("camera set region " + std::to_string(w) + "x" + std::to_string(h) + "+" +
                         std::to_string(x) + "+" + std::to_string(y) + " instead of the configured " +
                         std::to_string(cfg.width_px()) + "x" + std::to_string(cfg.height_px()));
    }
    if (arv_camera_get_pixel_format(camera, nullptr) != format) {
      throw SettingError("camera did not take pixel format " +
                         config::PixelFormat_Name(cfg.pixel_format()));
    }
    if (src.has_exposure_s()) {
      arv_camera_set_exposure_time(camera, src.exposure_s() * 1e6, &error);
      Check<SettingError>(error, "exposure " + std::to_string(src.exposure_s()) + " s");
    }
    if (src.has_gain_db()) {
      double lo = 0, hi = 0;
      arv_camera_get_gain_bounds(camera, &lo, &hi, &error);
      Check<std::runtime_error>(error, "reading gain bounds");
      if (src.gain_db() < lo || src.gain_db() > hi) {
        throw SettingError("gain " + std::to_string(src.gain_db()) + " outside the camera's " +
                           std::to_string(lo) + ".." + std::to_string(hi));
      }
      arv_camera_set_gain(camera, src.gain_db(), &error);
      Check<SettingError>(error, "gain");
    }
    if (src.hardware_trigger()) {
      arv_camera_set_trigger(camera, "Line0", &error);
      Check<SettingError>(error, "hardware trigger on Line0");
    } else {
      arv_camera_clear_triggers(camera, &error);
      g_clear_error(&error);  // cameras without trigger features free-run anyway
      if (src.has_frame_rate_hz()) {
        arv_camera_set_frame_rate(camera, src.frame_rate_hz(), &error);
        Check<SettingError>(error, "frame rate " + std::to_string(src.frame_rate_hz()) + " Hz");
      }
    }
    const double rate = arv_camera_get_frame_rate(camera, &error);
    g_clear_error(&error);
    period_ns = rate > 0 ? FromSeconds(1.0 / rate) : 0;
    if (src.has_frame_rate_hz() && src.hardware_trigger()) {
      period_ns = FromSeconds(1.0 / src.frame_rate_hz());
    }
    if (src.has_packet_size_bytes() && arv_camera_is_gv_device(camera)) {
      arv_camera_gv_set_packet_size(camera, static_cast<gint>(src.packet_size_bytes()), &error);
      Check<SettingError>(error, "packet size " + std::to_string(src.packet_size_bytes()));
    }

    stream = OpenGigeStream(camera, src.has_buffer_count() ? src.buffer_count() : 8, &error, nullptr,
                            src.frame_retention_s());
    Check<std::runtime_error>(error, "cannot open the stream");
    arv_camera_start_acquisition(camera, &error);
    Check<std::runtime_error>(error, "cannot start the acquisition");
  }
};

AravisCapture::AravisCapture(const config::Camera& camera, AravisCaptureOptions options)
    : camera_(camera), options_(options) {
  if (!camera_.has_aravis()) {
    throw std::invalid_argument("camera " + camera_.id() + ": no aravis source");
  }
  if (!camera_.aravis().has_serial() && !camera_.aravis().has_address()) {
    throw std::invalid_argument("camera " + camera_.id() + ": aravis source needs serial or address");
  }
  if (ToArv(camera_.pixel_format()) == 0) {
    throw std::invalid_argument("camera " + camera_.id() + ": pixel format must be set");
  }
  thread_ = std::thread([this] { Run(); });
}

AravisCapture::~AravisCapture() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
  for (std::thread& t : retiring_) t.join();
}

void AravisCapture::Retire(std::unique_ptr<Device> device) {
  // Closing a camera that has vanished runs into Aravis' GVCP timeouts (about 12 s on 0.8.26:
  // AcquisitionStop, stream and device teardown); do it aside so reconnecting need not wait.
  retiring_.emplace_back([d = std::move(device)]() mutable { d.reset(); });
}

std::optional<Frame> AravisCapture::Next(TimeNs timeout_ns) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] {
    return !queue_.empty() || stop_ || status_.state == CaptureState::kFailed;
  });
  if (queue_.empty()) return std::nullopt;
  Frame frame = std::move(queue_.front());
  queue_.pop_front();
  return frame;
}

CaptureStatus AravisCapture::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void AravisCapture::Fault(const std::string& what, CaptureState next) {
  const std::string message = "camera " + camera_.id() + " (" + Describe(camera_.aravis()) +
                              "): " + what;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.faults;
    status_.last_error = message;
    status_.state = next;
  }
  changed_.notify_all();
  static Throttle throttle(2 * kNsPerSecond);
  uint64_t held = 0;
  if (throttle.Allow(MonotonicNow(), &held)) {
    LogWarn("capture", message, held > 0 ? " (" + std::to_string(held) + " more held back)" : "");
  }
}

void AravisCapture::Run() {
  Link link;
  link.backoff_ns = options_.reconnect_initial_ns;
  auto stopping = [&] {
    std::lock_guard<std::mutex> lock(mutex_);
    return stop_;
  };
  while (!stopping()) {
    if (!link.device) {
      if (!Connect(link)) return;
      continue;
    }
    Device& device = *link.device;
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(device.stream, 50'000 /* us */);
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(device.stream, &completed, &failures, &underruns);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.underruns += underruns - link.underruns_seen;
    }
    link.underruns_seen = underruns;
    if (device.control_lost) {
      if (buffer != nullptr) arv_stream_push_buffer(device.stream, buffer);
      Fault("lost control of the camera (no heartbeat answer)", CaptureState::kReconnecting);
      Retire(std::move(link.device));
      continue;
    }
    if (buffer == nullptr) {
      if (MonotonicNow() - link.last_frame_ns > options_.stall_timeout_ns) {
        Fault("no frame for " + std::to_string(ToSeconds(options_.stall_timeout_ns)) + " s; reconnecting",
              CaptureState::kReconnecting);
        Retire(std::move(link.device));
        link.next_attempt_ns = 0;
      }
      continue;
    }
    TakeBuffer(buffer, link);
    arv_stream_push_buffer(device.stream, buffer);
  }
}

bool AravisCapture::Connect(Link& link) {
  const TimeNs now = MonotonicNow();
  if (now < link.next_attempt_ns) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::nanoseconds(link.next_attempt_ns - now), [&] { return stop_; });
    return true;
  }
  auto opened = std::make_unique<Device>();
  try {
    opened->Open(camera_);
  } catch (const SettingError& e) {
    Fault(e.what(), CaptureState::kFailed);
    return false;
  } catch (const std::exception& e) {
    Fault(std::string("cannot open: ") + e.what(),
          link.streamed_before ? CaptureState::kReconnecting : CaptureState::kConnecting);
    link.next_attempt_ns = MonotonicNow() + link.backoff_ns;
    link.backoff_ns = std::min(2 * link.backoff_ns, options_.reconnect_max_ns);
    return true;
  }
  link.device = std::move(opened);
  link.backoff_ns = options_.reconnect_initial_ns;
  link.last_frame_ns = MonotonicNow();
  link.last_stamp_ns = 0;
  link.underruns_seen = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (link.streamed_before) ++status_.reconnects;
    status_.state = CaptureState::kStreaming;
  }
  link.streamed_before = true;
  LogInfo("capture", "camera ", camera_.id(), " (", Describe(camera_.aravis()), ") streaming");
  return true;
}

void AravisCapture::TakeBuffer(ArvBuffer* buffer, Link& link) {
  const ArvBufferStatus status = arv_buffer_get_status(buffer);
  if (status != ARV_BUFFER_STATUS_SUCCESS) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.incomplete_buffers;
    status_.last_error = "camera " + camera_.id() + ": incomplete buffer (Aravis status " +
                         std::to_string(static_cast<int>(status)) + ")";
    return;
  }
  StreamBuffer b;
  b.pixel_format = FromArv(arv_buffer_get_image_pixel_format(buffer));
  b.width_px = arv_buffer_get_image_width(buffer);
  b.height_px = arv_buffer_get_image_height(buffer);
  b.data = arv_buffer_get_data(buffer, &b.size);
  b.timestamp_ns = static_cast<TimeNs>(arv_buffer_get_timestamp(buffer));
  b.frame_id = arv_buffer_get_frame_id(buffer);
  if (b.timestamp_ns == 0) {
    // Not taken at a trigger instant (a camera armed but not yet triggered): fusion could
    // not group it with the other cameras' frames. The camera is alive all the same.
    link.last_frame_ns = MonotonicNow();
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.unstamped_frames;
    return;
  }
  std::string problem;
  std::optional<Frame> frame = FrameFromBuffer(camera_, b, &problem);
  if (!frame) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.incomplete_buffers;
    status_.last_error = problem;
    return;
  }
  Deliver(std::move(*frame), link);
}

void AravisCapture::Deliver(Frame frame, Link& link) {
  uint64_t gap = 0;
  const TimeNs period_ns = link.device->period_ns;
  if (link.last_stamp_ns != 0 && period_ns > 0 && frame.trigger_stamp_ns > link.last_stamp_ns) {
    const double periods = static_cast<double>(frame.trigger_stamp_ns - link.last_stamp_ns) / period_ns;
    if (periods > 1.5) gap = static_cast<uint64_t>(std::llround(periods)) - 1;
  }
  link.last_stamp_ns = frame.trigger_stamp_ns;
  link.last_frame_ns = MonotonicNow();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_.dropped_frames += gap;
    ++status_.frames;
    if (queue_.size() >= options_.queue_capacity) {
      queue_.pop_front();
      ++status_.overruns;
    }
    queue_.push_back(std::move(frame));
  }
  changed_.notify_all();
}

}  // namespace asparagus::camera
