#include "sim/gige/camera_server.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "common/log.h"

namespace asparagus::sim::gige {

ArvPixelFormat ToArvPixelFormat(config::PixelFormat format) {
  switch (format) {
    case config::BAYER_RG8: return ARV_PIXEL_FORMAT_BAYER_RG_8;
    case config::RGB8: return ARV_PIXEL_FORMAT_RGB_8_PACKED;
    case config::MONO8: return ARV_PIXEL_FORMAT_MONO_8;
    default: return 0;
  }
}

int BytesPerPixel(config::PixelFormat format) { return format == config::RGB8 ? 3 : 1; }

// The server's common trigger grid. Aravis' fake cameras send at the multiples of their frame
// period (whole microseconds) of the real-time clock, waking at or just after them, so the grid
// index of "now" is the trigger being sent. Trigger 0 is the first one any camera sends, or with
// start_together a few periods after the last camera started streaming: far enough ahead that
// every camera's thread, each waking on its own at the grid, reaches it.
struct TriggerClock {
  TriggerClock(const ServerOptions& options, int cameras)
      : period_us(std::max<int64_t>(1, std::llround(1e6 / options.rate_hz))),
        period_ns(period_us * 1000),
        cameras(cameras),
        wait_for(options.start_together ? cameras : 1),
        wait_timeout_us(std::llround(options.start_together_timeout_s * 1e6)),
        lead(options.start_together ? kStartLeadPeriods : 0) {}
  // A camera's first frame request.
  void CameraStreams(int64_t now_real_us) {
    int64_t unset = kUnset;
    first_streaming_us.compare_exchange_strong(unset, now_real_us);
    ++streaming;
  }
  // The trigger to send now; none before trigger 0.
  std::optional<int64_t> TriggerAt(int64_t now_real_us) {
    const int64_t grid = now_real_us / period_us;
    if (first_grid.load() == kUnset) {
      const int n = streaming.load();
      const bool timed_out = now_real_us - first_streaming_us.load() >= wait_timeout_us;
      if (n < wait_for && !timed_out) return std::nullopt;
      int64_t expected = kUnset;
      if (first_grid.compare_exchange_strong(expected, grid + lead) && n < wait_for) {
        LogWarn("sim_gige", "trigger 0 after waiting ", wait_timeout_us / 1e6, " s with ", n, " of ",
                cameras, " cameras streaming");
      }
    }
    const int64_t k = grid - first_grid.load();
    if (k < 0) return std::nullopt;
    return k;
  }
  static constexpr int64_t kUnset = INT64_MIN;
  // 5 periods (90 ms at 55 Hz): a camera thread late by less still sends trigger 0.
  static constexpr int64_t kStartLeadPeriods = 5;
  const int64_t period_us;
  const TimeNs period_ns;
  const int cameras, wait_for;
  const int64_t wait_timeout_us, lead;
  std::atomic<int> streaming{0};
  std::atomic<int64_t> first_streaming_us{kUnset};
  std::atomic<int64_t> first_grid{kUnset};
  std::atomic<int64_t> released{-1};  // lockstep: the newest trigger released
};

// The fill hook of one fake camera: picks the trigger, copies the frame (or the selected region of
// it) into the outgoing buffer and stamps it.
class CameraFeed {
 public:
  CameraFeed(int index, CameraSpec spec, FrameProvider* frames, TriggerClock* clock,
             ServerOptions options)
      : index_(index), spec_(std::move(spec)), frames_(frames), clock_(clock), options_(options) {}

  const CameraSpec& spec() const { return spec_; }

  // Power-on settings of a (new) fake camera, and the hook.
  void Attach(ArvFakeCamera* fake) {
    fake_ = fake;
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, spec_.width_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, spec_.height_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, spec_.width_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, spec_.height_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT,
                                   ToArvPixelFormat(spec_.pixel_format));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                   static_cast<guint32>(clock_->period_us));
    // In trigger mode the camera's period is 1e6 / frequency truncated: aim inside the microsecond.
    arv_fake_camera_set_trigger_frequency(fake, 1e6 / (static_cast<double>(clock_->period_us) + 0.5));
    stream_port_ = 0;
    stream_has_frame_ = false;
    stream_last_trigger_ = -1;
    saved_period_us_ = 0;
    arv_fake_camera_set_fill_pattern(fake, &CameraFeed::Fill, this);
  }

  ServedCameraStats Stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }
  bool PastEnd() const { return past_end_.load(); }
  bool Streamed() const { return streamed_.load(); }

 private:
  guint16 StreamPort() const {
    GSocketAddress* address = arv_fake_camera_get_stream_address(fake_);
    const guint16 port = g_inet_socket_address_get_port(G_INET_SOCKET_ADDRESS(address));
    g_object_unref(address);
    return port;
  }

  // Whether a late stream can catch up: free-running at the server's own frame period. A client
  // that switched TriggerMode on (the camera then waits for the trigger frequency) or chose its
  // own period keeps its setting, and a late wake skips to the grid as it would on a camera.
  bool CanCatchUp() const {
    guint32 mode = 0, period = 0;
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &mode);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US, &period);
    const guint32 own = static_cast<guint32>(clock_->period_us);
    return mode == 0 && (saved_period_us_ != 0 ? period == saved_period_us_ / 2 : period == own);
  }

  // While behind the grid the fake camera wakes at half its frame period (it reads the register
  // before each wait), then at its period again, which puts it back on its grid.
  void CatchUp(bool behind) {
    if (behind == (saved_period_us_ != 0)) return;
    if (!behind) return RestorePeriod();
    saved_period_us_ = static_cast<guint32>(clock_->period_us);
    if (saved_period_us_ < 2) {
      saved_period_us_ = 0;
      return;
    }
    arv_fake_camera_write_register(fake_, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                   saved_period_us_ / 2);
  }

  // Undoes CatchUp's halving, unless a client has written the period since.
  void RestorePeriod() {
    if (saved_period_us_ == 0) return;
    guint32 period = 0;
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US, &period);
    if (period == saved_period_us_ / 2) {
      arv_fake_camera_write_register(fake_, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                     saved_period_us_);
    }
    saved_period_us_ = 0;
  }

  static void Fill(ArvBuffer* buffer, void* self, guint32, guint32, ArvPixelFormat format) {
    auto* feed = static_cast<CameraFeed*>(self);
    if (feed->options_.lockstep) {
      feed->FillLockstep(buffer, format);
    } else {
      feed->FillBuffer(buffer, format);
    }
  }

  // Lockstep: the camera waits for the server's software trigger (Release), whatever mode a
  // client left it in; polled every millisecond.
  void EnsureSoftwareTrigger() {
    guint32 mode = 0, source = 0;
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &mode);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, &source);
    if (mode == 1 && source == kSoftwareTriggerSource) return;
    arv_fake_camera_write_register(fake_, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, 1);
    arv_fake_camera_write_register(fake_, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, kSoftwareTriggerSource);
    // Aravis' fake camera checks for a software trigger once per 1 / frequency and spins through
    // the last millisecond before each check: at 1000 Hz every camera thread spun all the time,
    // stealing a core from the nodes under test. At 100 Hz a release waits 5 ms on average.
    arv_fake_camera_set_trigger_frequency(fake_, kLockstepPollHz);
  }

  // A stream gets every released trigger once, in order, from the newest released when it began.
  void FillLockstep(ArvBuffer* buffer, ArvPixelFormat format) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!streamed_.exchange(true)) clock_->CameraStreams(g_get_real_time());
    const guint16 port = StreamPort();
    if (port != stream_port_) {
      stream_port_ = port;
      stream_has_frame_ = false;
      stream_last_trigger_ = -1;
    }
    EnsureSoftwareTrigger();
    const int64_t released = clock_->released.load();
    const int64_t next = stream_last_trigger_ < 0 ? released : stream_last_trigger_ + 1;
    std::shared_ptr<const cv::Mat> frame;
    if (released >= 0 && next <= released) {
      stream_last_trigger_ = next;
      stats_.last_trigger = next;
      if (next >= frames_->TriggerCount()) {
        past_end_ = true;
      } else {
        frame = Fitting(frames_->Frame(index_, next), format);
        if (!frame) ++stats_.frames_dropped;
      }
    }
    if (frame) return Send(buffer, *frame, frames_->TriggerStamp(next));
    if (!stream_has_frame_) return SendBlack(buffer, 0);  // shows the client its camera is alive
    arv_buffer_set_frame_id(buffer, frame_id_);  // a duplicate: the client discards it
  }

  // The frame, or null when it cannot fill the region and pixel format the client asked for.
  std::shared_ptr<const cv::Mat> Fitting(std::shared_ptr<const cv::Mat> frame, ArvPixelFormat format) {
    if (!frame) return frame;
    const Region r = ClientRegion();
    const bool fits = format == ToArvPixelFormat(spec_.pixel_format) && r.x + r.width <= static_cast<guint32>(frame->cols) &&
                      r.y + r.height <= static_cast<guint32>(frame->rows) &&
                      static_cast<size_t>(r.width) * BytesPerPixel(spec_.pixel_format) * r.height <=
                          arv_fake_camera_get_payload(fake_);
    if (fits) return frame;
    if (stats_.format_mismatches++ == 0) {
      LogWarn("sim_gige", "camera ", spec_.serial, ": client asked for pixel format 0x", std::hex, format, std::dec,
              " region ", r.width, "x", r.height, "+", r.x, "+", r.y, "; the frames are ", frame->cols, "x",
              frame->rows, " ", config::PixelFormat_Name(spec_.pixel_format), "; not sending");
    }
    return nullptr;
  }

  struct Region {
    guint32 width = 0, height = 0, x = 0, y = 0;
  };
  Region ClientRegion() const {
    Region r;
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_WIDTH, &r.width);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &r.height);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_X_OFFSET, &r.x);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, &r.y);
    return r;
  }

  void Send(ArvBuffer* buffer, const cv::Mat& frame, TimeNs stamp) {
    const Region r = ClientRegion();
    const size_t row_bytes = static_cast<size_t>(r.width) * BytesPerPixel(spec_.pixel_format);
    auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
    for (guint32 row = 0; row < r.height; ++row) {
      std::memcpy(data + row * row_bytes, frame.ptr<uint8_t>(r.y + row) + r.x * BytesPerPixel(spec_.pixel_format),
                  row_bytes);
    }
    ++stats_.frames_sent;
    Stamp(buffer, stamp);
  }

  // Black, untriggered when `stamp` is 0.
  void SendBlack(ArvBuffer* buffer, TimeNs stamp) {
    const Region r = ClientRegion();
    const size_t bytes = static_cast<size_t>(r.width) * BytesPerPixel(spec_.pixel_format) * r.height;
    auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
    std::memset(data, 0, std::min(arv_fake_camera_get_payload(fake_), bytes));
    ++(stamp != 0 ? stats_.black_frames : stats_.untriggered_frames);
    Stamp(buffer, stamp);
  }

  void Stamp(ArvBuffer* buffer, TimeNs stamp) {
    arv_buffer_set_timestamp(buffer, static_cast<guint64>(stamp));
    arv_buffer_set_frame_id(buffer, ++frame_id_);
    stream_has_frame_ = true;
  }

  void FillBuffer(ArvBuffer* buffer, ArvPixelFormat format) {
    std::lock_guard<std::mutex> lock(mutex_);
    const int64_t now_us = g_get_real_time();
    if (!streamed_.exchange(true)) clock_->CameraStreams(now_us);
    // A new stream (a new client, or one reopened) has a new port and takes whatever frame id
    // comes first, so a repeat is only discarded on the stream that had the original. A pause
    // is not a sign of it: under load this thread can be late by several periods.
    const guint16 port = StreamPort();
    if (port != stream_port_) {
      stream_port_ = port;
      stream_has_frame_ = false;
      stream_armed_ = false;
      stream_last_trigger_ = -1;
      RestorePeriod();  // a stream that stopped while catching up
    }

    // None before trigger 0 (start_together): the frame goes out black, stamped 0.
    const std::optional<int64_t> due = clock_->TriggerAt(now_us);
    std::optional<int64_t> trigger = due;
    // A stream that was sending untriggered frames when trigger 0 came starts with trigger 0
    // however late this thread wakes after it (sent late, as a triggered camera's frame can be):
    // Aravis 0.8's fake camera thread, waking just past a frame instant, polls for 100 ms (its
    // poll timeout is computed unsigned and wraps), and would miss several triggers.
    if (trigger && stream_armed_) trigger = 0;
    stream_armed_ = !trigger;
    // A stream gets its triggers in order. This thread can wake a period or more late (load, or
    // the 100 ms poll above): it then sends the trigger after the last one sent, late, instead of
    // skipping the ones between, and wakes twice per period until it has caught up with the grid.
    // Behind by more than kMaxCatchUpUs (a pause of the stream, a process stopped), or when it
    // cannot catch up (CanCatchUp), it skips to the grid (counted as triggers_skipped).
    const bool in_order = CanCatchUp();
    bool repeat = false;  // no trigger since the last one sent: a wake within the same period
    if (trigger && stream_last_trigger_ >= 0) {
      const int64_t behind = *trigger - (stream_last_trigger_ + 1);
      if (behind < 0) {
        repeat = true;
      } else if (behind > 0 && in_order && behind * clock_->period_us <= kMaxCatchUpUs) {
        trigger = stream_last_trigger_ + 1;
        ++stats_.triggers_sent_late;
      } else if (behind > 0) {
        stats_.triggers_skipped += static_cast<uint64_t>(behind);
      }
    }
    if (trigger && !repeat) {
      if (in_order) {
        CatchUp(*trigger < *due);
      } else {
        RestorePeriod();
      }
      stream_last_trigger_ = *trigger;
    }
    const int64_t k = trigger.value_or(0);
    const int64_t n = frames_->TriggerCount();
    std::shared_ptr<const cv::Mat> frame;
    TimeNs stamp = 0;
    if (trigger && !repeat && (k < n || options_.loop)) {
      const int64_t t = k % n, lap = k / n;
      const TimeNs lap_ns =
          frames_->TriggerStamp(n - 1) - frames_->TriggerStamp(0) + clock_->period_ns;
      stamp = options_.wall_clock_stamps ? (clock_->first_grid.load() + k) * clock_->period_ns
                                         : frames_->TriggerStamp(t) + lap * lap_ns;
      frame = frames_->Frame(index_, t);
      stats_.last_trigger = k;
      if (!frame) ++stats_.frames_dropped;
    } else if (trigger && !repeat) {
      past_end_ = true;
    }

    guint32 width = 0, height = 0, x = 0, y = 0;
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_WIDTH, &width);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &height);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_X_OFFSET, &x);
    arv_fake_camera_read_register(fake_, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, &y);
    const int bpp = BytesPerPixel(spec_.pixel_format);
    const size_t row_bytes = static_cast<size_t>(width) * bpp;
    const size_t payload = arv_fake_camera_get_payload(fake_);
    if (frame) {
      const bool fits = format == ToArvPixelFormat(spec_.pixel_format) &&
                        x + width <= static_cast<guint32>(frame->cols) &&
                        y + height <= static_cast<guint32>(frame->rows) &&
                        row_bytes * height <= payload;
      if (!fits) {
        if (stats_.format_mismatches++ == 0) {
          LogWarn("sim_gige", "camera ", spec_.serial, ": client asked for pixel format 0x",
                  std::hex, format, std::dec, " region ", width, "x", height, "+", x, "+", y,
                  "; the frames are ", frame->cols, "x", frame->rows, " ",
                  config::PixelFormat_Name(spec_.pixel_format), "; not sending");
        }
        frame.reset();
      }
    }

    auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
    if (!frame && (!stream_has_frame_ || !trigger) && !repeat) {
      // Nothing earlier to repeat: send black with this trigger's stamp. Untriggered, with a new
      // frame id too, so that the client receives it (and can tell it carries no trigger) and
      // sees the camera alive while trigger 0 waits.
      std::memset(data, 0, std::min(payload, row_bytes * height));
      ++(trigger ? stats_.black_frames : stats_.untriggered_frames);
    } else if (!frame) {
      arv_buffer_set_frame_id(buffer, frame_id_);  // a duplicate: the client discards it
      return;
    } else {
      for (guint32 r = 0; r < height; ++r) {
        std::memcpy(data + r * row_bytes, frame->ptr<uint8_t>(y + r) + x * bpp, row_bytes);
      }
      ++stats_.frames_sent;
    }
    arv_buffer_set_timestamp(buffer, static_cast<guint64>(stamp));
    arv_buffer_set_frame_id(buffer, ++frame_id_);
    stream_has_frame_ = true;
  }

  const int index_;
  const CameraSpec spec_;
  FrameProvider* const frames_;
  TriggerClock* const clock_;
  const ServerOptions options_;
  ArvFakeCamera* fake_ = nullptr;
  mutable std::mutex mutex_;
  ServedCameraStats stats_;
  guint64 frame_id_ = 0;
  guint16 stream_port_ = 0;
  bool stream_has_frame_ = false;
  bool stream_armed_ = false;  // this stream sent untriggered frames and no triggered one yet
  int64_t stream_last_trigger_ = -1;  // the last trigger this stream was sent (or dropped)
  guint32 saved_period_us_ = 0;       // the frame period while catching up at half of it, or 0
  // ~2.5 times Aravis' 100 ms oversleep: later than that is a pause, not a late thread.
  static constexpr int64_t kMaxCatchUpUs = 250'000;
  // The fake camera's TriggerSource value of "Software".
  static constexpr guint32 kSoftwareTriggerSource = 1;
  static constexpr double kLockstepPollHz = 100;
  std::atomic<bool> past_end_{false};
  std::atomic<bool> streamed_{false};
};

namespace {

void CheckSpec(const CameraSpec& spec, const FrameProvider& frames, int index) {
  const std::string name = "camera " + std::to_string(index) + " (serial '" + spec.serial + "')";
  if (spec.serial.empty() || spec.serial.size() > 15) {
    throw std::invalid_argument(name + ": serial must have 1 to 15 characters");
  }
  if (ToArvPixelFormat(spec.pixel_format) == 0) {
    throw std::invalid_argument(name + ": pixel format must be BAYER_RG8, RGB8 or MONO8");
  }
  if (spec.width_px < 16 || spec.height_px < 16 || spec.width_px > 16384 ||
      spec.height_px > 16384) {
    throw std::invalid_argument(name + ": size must be 16..16384 px");
  }
  if (frames.TriggerCount() <= 0) throw std::invalid_argument("frame provider has no triggers");
}

void CheckOptions(const ServerOptions& options) {
  if (!(options.rate_hz > 0 && options.rate_hz <= 1000)) {
    throw std::invalid_argument("rate_hz must be in (0, 1000], got " +
                                std::to_string(options.rate_hz));
  }
  if (!(options.start_together_timeout_s > 0 && options.start_together_timeout_s <= 3600)) {
    throw std::invalid_argument("start_together_timeout_s must be in (0, 3600], got " +
                                std::to_string(options.start_together_timeout_s));
  }
}

}  // namespace

bool IsLocalAddress(const std::string& address) {
  in_addr wanted{};
  if (inet_pton(AF_INET, address.c_str(), &wanted) != 1) return false;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return false;
  bool found = false;
  for (ifaddrs* a = list; a != nullptr && !found; a = a->ifa_next) {
    if (a->ifa_addr != nullptr && a->ifa_addr->sa_family == AF_INET) {
      found = reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr == wanted.s_addr;
    }
  }
  freeifaddrs(list);
  return found;
}

bool EnterPrivateLoopback(int address_count, std::string* error) {
  if (unshare(CLONE_NEWNET) != 0) {
    *error = std::string("unshare(CLONE_NEWNET) failed: ") + std::strerror(errno) +
             " (needs CAP_SYS_ADMIN)";
    return false;
  }
  if (std::system("ip link set lo up") != 0) {
    *error = "'ip link set lo up' failed in the new network namespace";
    return false;
  }
  for (int i = 2; i <= address_count; ++i) {
    const std::string cmd = "ip addr add 127.0.0." + std::to_string(i) + "/8 dev lo";
    if (std::system(cmd.c_str()) != 0) {
      *error = "'" + cmd + "' failed";
      return false;
    }
  }
  return true;
}

CameraServer::CameraServer(std::vector<CameraSpec> cameras, std::shared_ptr<FrameProvider> frames,
                           ServerOptions options)
    : frames_(std::move(frames)), options_(options) {
  CheckOptions(options_);
  if (!frames_) throw std::invalid_argument("CameraServer: no frame provider");
  clock_ = std::make_unique<TriggerClock>(options_, static_cast<int>(cameras.size()));
  for (size_t i = 0; i < cameras.size(); ++i) {
    CheckSpec(cameras[i], *frames_, static_cast<int>(i));
    feeds_.push_back(std::make_unique<CameraFeed>(static_cast<int>(i), std::move(cameras[i]),
                                                  frames_.get(), clock_.get(), options_));
  }
  cameras_.assign(feeds_.size(), nullptr);
  try {
    for (int i = 0; i < camera_count(); ++i) StartCamera(i);
  } catch (...) {
    for (int i = 0; i < camera_count(); ++i) StopCamera(i);
    throw;
  }
}

CameraServer::~CameraServer() {
  for (int i = 0; i < camera_count(); ++i) StopCamera(i);
}

const CameraSpec& CameraServer::spec(int camera) const { return feeds_.at(camera)->spec(); }

void CameraServer::StartCamera(int camera) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (cameras_.at(camera) != nullptr) return;
  const CameraSpec& spec = feeds_[camera]->spec();
  if (!IsLocalAddress(spec.address)) {
    throw std::runtime_error("camera '" + spec.serial + "': address '" + spec.address +
                             "' is not on a local interface (add it with `ip addr add " +
                             spec.address + "/8 dev lo`, or run in a private namespace)");
  }
  ArvGvFakeCamera* gv = arv_gv_fake_camera_new(spec.address.c_str(), spec.serial.c_str());
  if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
    if (gv != nullptr) g_object_unref(gv);
    throw std::runtime_error("camera '" + spec.serial + "': cannot serve GigE Vision on " +
                             spec.address + ":3956 (port taken by another camera or program?)");
  }
  feeds_[camera]->Attach(arv_gv_fake_camera_get_fake_camera(gv));
  cameras_[camera] = gv;
}

void CameraServer::StopCamera(int camera) {
  ArvGvFakeCamera* gv = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::swap(gv, cameras_.at(camera));
  }
  if (gv != nullptr) g_object_unref(gv);  // joins the camera's thread
}

bool CameraServer::IsRunning(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cameras_.at(camera) != nullptr;
}

ServedCameraStats CameraServer::Stats(int camera) const { return feeds_.at(camera)->Stats(); }

std::optional<TimeNs> CameraServer::FirstTriggerStamp() const {
  const int64_t first = clock_->first_grid.load();
  if (first == TriggerClock::kUnset) return std::nullopt;
  return first * clock_->period_ns;
}

TimeNs CameraServer::TriggerPeriod() const { return clock_->period_ns; }

void CameraServer::Release(int64_t trigger) {
  clock_->released = trigger;
  std::lock_guard<std::mutex> lock(mutex_);
  for (ArvGvFakeCamera* gv : cameras_) {
    if (gv == nullptr) continue;
    arv_fake_camera_write_register(arv_gv_fake_camera_get_fake_camera(gv), ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE, 1);
  }
}

bool CameraServer::AllStreamed() const {
  for (const auto& feed : feeds_) {
    if (!feed->Streamed()) return false;
  }
  return true;
}

std::vector<bool> CameraServer::Delivers(int64_t trigger) const {
  std::vector<bool> delivers;
  for (int c = 0; c < camera_count(); ++c) delivers.push_back(frames_->Frame(c, trigger) != nullptr);
  return delivers;
}

bool CameraServer::Finished() const {
  if (options_.loop) return false;
  bool any = false;
  for (const auto& feed : feeds_) {
    if (!feed->Streamed()) continue;
    any = true;
    if (!feed->PastEnd()) return false;
  }
  return any;
}

InProcessCamera::InProcessCamera(CameraSpec spec, std::shared_ptr<FrameProvider> frames,
                                 int camera_index, ServerOptions options)
    : frames_(std::move(frames)) {
  CheckOptions(options);
  if (!frames_) throw std::invalid_argument("InProcessCamera: no frame provider");
  CheckSpec(spec, *frames_, camera_index);
  clock_ = std::make_unique<TriggerClock>(options, 1);
  feed_ = std::make_unique<CameraFeed>(camera_index, std::move(spec), frames_.get(), clock_.get(),
                                       options);
  arv_enable_interface("Fake");
  GError* error = nullptr;
  camera_ = arv_camera_new("Fake_1", &error);
  if (camera_ == nullptr) {
    const std::string reason = error != nullptr ? error->message : "unknown error";
    g_clear_error(&error);
    throw std::runtime_error("InProcessCamera: cannot open Aravis device Fake_1: " + reason);
  }
  ArvDevice* device = arv_camera_get_device(camera_);
  feed_->Attach(arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(device)));
}

InProcessCamera::~InProcessCamera() {
  if (camera_ != nullptr) g_object_unref(camera_);
}

ServedCameraStats InProcessCamera::Stats() const { return feed_->Stats(); }

}  // namespace asparagus::sim::gige
