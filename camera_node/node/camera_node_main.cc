// camera_node CONFIG: one camera's process. Captures frames (Aravis camera or dataset), turns each
// into a ground-plane tile with the camera library and publishes it on rt/asparagus/ground_tiles;
// follows rt/asparagus/calibration; sends sparse features for calib_node at a low rate; reports
// on rt/diagnostics.
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "common/feature_msgs.h"
#include "camera_node/camera_pipeline.h"
#include "camera_node/capture/capture.h"
#include "camera_node/capture/frame_recording.h"
#include "camera_node/camera_node_config.pb.h"
#include "common/frame_decode.h"
#include "camera_node/feature_slots.h"
#include "camera_node/learned_model.pb.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/diagnostics.h"
#include "common/lockstep.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/stats.h"
#include "common/topics.h"
#include "common/worker.h"

namespace asparagus::camera {
namespace {

constexpr const char* kComponent = "camera_node";

struct Setup {
  config::CameraNodeConfig node;
  config::Rig rig;
  std::string rig_path;
  const config::Camera* camera = nullptr;
  std::optional<config::LearnedModel> model;
};

Setup LoadSetup(const std::string& path) {
  Setup s;
  s.node = LoadConfig<config::CameraNodeConfig>(path);
  s.rig_path = ResolveConfigPath(path, s.node.rig_file());
  s.rig = LoadRig(s.rig_path);
  for (const auto& c : s.rig.camera()) {
    if (c.id() == s.node.camera_id()) s.camera = &c;
  }
  if (s.camera == nullptr) {
    std::string known;
    for (const auto& c : s.rig.camera()) known += (known.empty() ? "" : ", ") + c.id();
    throw ConfigError(path + ": camera_id: camera '" + s.node.camera_id() + "' is not in " + s.rig_path +
                      " (it has: " + known + ")\n");
  }
  if (s.node.map_method() == config::LEARNED) {
    if (!s.node.has_classifier_file()) throw ConfigError(path + ": classifier_file: required by map_method LEARNED\n");
    s.model = LoadConfig<config::LearnedModel>(ResolveConfigPath(path, s.node.classifier_file()));
  }
  return s;
}

// The recorder of the frames when the config asks for one (record_frames), else null.
std::unique_ptr<FrameRecorder> OpenFrameRecorder(const Setup& setup, const std::string& config_path) {
  if (!setup.node.has_record_frames()) return nullptr;
  const config::FrameRecording& r = setup.node.record_frames();
  FrameRecorderOptions options;
  options.compression = r.compression() == config::FRAME_COMPRESSION_NONE  ? recording::mcap::Compression::kNone
                        : r.compression() == config::FRAME_COMPRESSION_ZSTD ? recording::mcap::Compression::kZstd
                                                                            : recording::mcap::Compression::kLz4;
  options.queue_limit_bytes = uint64_t{r.queue_mb()} << 20;
  const std::string configured = ResolveConfigPath(config_path, r.path());
  const std::string path = FrameRecorder::FreePath(configured);
  if (path != configured) {
    LogWarn(kComponent, setup.node.camera_id(), ": ", configured, " exists (frames before a restart, or an earlier run's): kept");
  }
  auto recorder = std::make_unique<FrameRecorder>(setup.node.camera_id(), options, path);
  LogInfo(kComponent, setup.node.camera_id(), ": recording its frames to ", path);
  return recorder;
}

// A frame's stages (issue 36's budget), kept for the diagnostics: trigger to frame in hand
// (capture and queue), map and warp, tile conversion and write, the whole, and trigger to tile.
struct FrameFigures {
  RecentPercentiles capture_ms{2048}, map_warp_ms{2048}, publish_ms{2048}, process_ms{2048}, latency_ms{2048};
  uint64_t published = 0, bad_frames = 0;
  uint64_t window_frames = 0;  // since window_start, for the frame rate
  TimeNs window_start = MonotonicNow();
};

ProbabilityMapper MakeMapper(const Setup& setup) {
  config::MapOptions map_options = setup.node.map_options();
  // Unset: what the camera delivers (the rig camera's encoding; LINEAR when the rig does not say).
  if (!map_options.has_input_encoding()) {
    map_options.set_input_encoding(setup.camera->encoding() == config::SRGB ? config::SRGB : config::LINEAR);
  }
  return ProbabilityMapper(setup.node.map_method(), map_options, setup.model ? &*setup.model : nullptr);
}

// The node: the camera pipeline wired to its frame source, DDS and the clocks.
class CameraNode {
 public:
  CameraNode(const Setup& setup, const std::string& config_path)
      : setup_(setup),
        id_(setup.node.camera_id()),
        lockstep_(setup.node.pacing() == config::LOCKSTEP),
        tile_grid_(ToTileGrid(setup.rig.ground_region())),
        participant_(setup.node.dds().domain_id(), "camera_node/" + id_),
        // Lockstep: the writer keeps its last tiles for a restarted fusion_node (common/topics.h).
        tiles_(participant_, lockstep_ ? topics::GroundTilesLockstep::kProfile : topics::GroundTiles::kProfile),
        features_(participant_),
        diagnostics_(participant_, "camera_node/" + id_, id_),
        progress_publisher_(participant_, "camera_node/" + id_),
        pipeline_(MakeMapper(setup), GroundWarp::Build(NominalCalibration(setup.rig, id_), tile_grid_, kMapBinning)),
        source_(OpenFrameSource(*setup.camera, std::filesystem::path(setup.rig_path).parent_path().string(), lockstep_)),
        frame_recorder_(OpenFrameRecorder(setup, config_path)),
        diagnostics_period_(FromSeconds(1 / setup.node.diagnostics_rate_hz())) {
    if (lockstep_ && !setup.node.calibrator_node().empty()) follower_.emplace(setup.node.calibrator_node());
    if (setup.node.features_rate_hz() > 0) {
      feature_slots_.emplace(setup.node.features_rate_hz(), setup.rig.trigger_rate_hz());
    }
  }

  int Run() {
    MakeReaders();
    if (lockstep_ &&
        !dds::WaitUntilMatched([&] { return tiles_.MatchedReaders() >= 1; }, kComponent, "fusion's tile reader (lockstep)")) {
      return 0;
    }
    PublishProgress([](NodeProgress&) {});
    LogInfo(kComponent, id_, ": started (", setup_.rig.camera_size(), " cameras in the rig)");
    const int code = MainLoop();
    if (code != 0) return code;
    if (frame_recorder_) {
      frame_recorder_->Stop();
      const FrameRecordingStats r = frame_recorder_->Stats();
      LogInfo(kComponent, id_, ": frames recorded ", r.recorded, ", dropped ", r.dropped,
              r.error ? ", stopped: " + *r.error : "");
    }
    // Closing a camera that stopped answering can take Aravis about 12 s; the process is ending, so
    // the source is left to the operating system and the DDS entities are deleted cleanly. The
    // trigger reader, which releases frames of the source, goes first.
    triggers_.reset();
    (void)source_.release();
    if (!dds::AwaitAcknowledgments(kNsPerSecond, progress_publisher_, tiles_, features_)) {
      LogWarn(kComponent, id_, ": a reader had not acknowledged every progress, tile or feature within 1 s of the end");
    }
    return 0;
  }

 private:
  void MakeReaders() {
    calibration_.emplace(participant_, [this](const auto& msg, const auto&) { OnCalibration(msg); });
    if (follower_) {
      calibrator_progress_.emplace(participant_, [this](const auto& msg, const auto&) {
        if (msg.node() != setup_.node.calibrator_node()) return;
        std::lock_guard<std::mutex> lock(follower_mutex_);
        follower_->OnCalibratorProgress(msg.calibration_version());
        calibration_changed_.notify_all();
      });
    }
    // A recording in lockstep hands a frame on once its trigger is announced, as a camera exposes
    // once the trigger source fires it (deploy/README.md, "Pacing").
    if (source_->PacedByRelease()) {
      triggers_.emplace(participant_,
                        [this](const auto& msg, const auto&) { source_->Release(FromMsgTime(msg.header().stamp())); });
    }
  }

  // Publishes the progress after `update`. Lockstep: a frame waits for the calibration the
  // calibrator published, under a mutex of its own: a progress published under progress_mutex_ is
  // delivered to this process's progress reader on the publishing thread, under the reader's lock,
  // which that reader's callback holds too.
  void PublishProgress(const std::function<void(NodeProgress&)>& update) {
    uint32_t held = 0;
    {
      std::lock_guard<std::mutex> lock(progress_mutex_);
      update(progress_);
      progress_publisher_.Publish(progress_);
      held = progress_.calibration_version;
    }
    if (!follower_) return;
    std::lock_guard<std::mutex> lock(follower_mutex_);
    follower_->OnHeld(held);
    calibration_changed_.notify_all();
  }

  // A new calibration: its warp maps are built off the frame loop (in lockstep before the node
  // reports having it) and taken from the frame its calibration applies to. A malformed one throws
  // before it is taken: counted, and dds::Reader logs it.
  void OnCalibration(const asparagus_msgs::msg::RigCalibration& msg) {
    if (msg.version() <= newest_version_.load()) return;
    RigCalibration calibration;
    try {
      calibration = FromMsg(msg);
    } catch (const std::invalid_argument&) {
      rejected_calibrations_ += 1;
      throw;
    }
    const CameraCalibration* cal = calibration.Find(id_);
    if (cal == nullptr) {
      rejected_calibrations_ += 1;
      LogWarn(kComponent, "calibration version ", calibration.version, " has no camera '", id_, "': ignored");
      return;
    }
    newest_version_ = calibration.version;
    const TimeNs apply_from = calibration.apply_from_ns;
    if (lockstep_) return BuildWarp(*cal, apply_from);
    warp_builder_.Post([this, cal = *cal, apply_from] { BuildWarp(cal, apply_from); });
  }

  void BuildWarp(const CameraCalibration& cal, TimeNs apply_from) {
    pipeline_.SetWarp(GroundWarp::Build(cal, tile_grid_, kMapBinning), apply_from);
    LogInfo(kComponent, "calibration version ", cal.calibration_version, " ready, for frames from ", apply_from, " ns");
    PublishProgress([&](NodeProgress& p) { p.calibration_version = cal.calibration_version; });
  }

  // Lockstep: until the calibration in force is held (CalibrationFollower); false on a shutdown.
  bool AwaitCalibration() {
    std::unique_lock<std::mutex> lock(follower_mutex_);
    TimeNs next_note = MonotonicNow() + 10 * kNsPerSecond;
    while (follower_ && !follower_->MayProcess()) {
      if (ShutdownRequested()) return false;
      calibration_changed_.wait_for(lock, std::chrono::milliseconds(100));
      if (MonotonicNow() >= next_note) {
        next_note += 10 * kNsPerSecond;
        LogInfo(kComponent, id_, ": a frame waits for ", follower_->Waiting());
      }
    }
    return true;
  }

  void SendFeatures(const Frame& f) {
    cv::Mat grey;
    cv::cvtColor(DecodeRgb(f), grey, cv::COLOR_RGB2GRAY);
    features_.Write(ToMsg(ExtractFeatures(grey, f.camera_id, f.trigger_stamp_ns, setup_.node.features())));
    PublishProgress([](NodeProgress& p) { ++p.outputs; });
  }

  // Returns the exit code: 0 at a shutdown or the source's end, 1 when the capture failed.
  int MainLoop() {
    TimeNs next_diagnostics = MonotonicNow();
    while (!ShutdownRequested()) {
      std::optional<Frame> frame = source_->Next(FromSeconds(0.1));
      const CaptureStatus status = source_->Status();
      if (frame && !AwaitCalibration()) break;
      if (frame) {
        OnFrame(std::move(*frame));
      } else if (status.state == CaptureState::kFinished) {
        LogInfo(kComponent, id_, ": source finished (dataset or recording) after ", figures_.published, " tiles");
        break;
      } else if (status.state == CaptureState::kFailed) {
        LogError(kComponent, id_, ": capture failed: ", status.last_error);
        return 1;
      }
      const TimeNs now = MonotonicNow();
      if (now >= next_diagnostics) {
        next_diagnostics = now + diagnostics_period_;
        PublishDiagnostics(status, now);
      }
    }
    return 0;
  }

  void OnFrame(Frame frame) {
    const TimeNs t0 = MonotonicNow();
    figures_.capture_ms.Add(ToSeconds(WallClockNow() - frame.trigger_stamp_ns) * 1e3);
    // The frame as captured, before any processing (its cost counts in process_ms only).
    if (frame_recorder_) frame_recorder_->Record(frame);
    try {
      const TimeNs map_start = MonotonicNow();
      pipeline_.Process(frame, &tile_);
      const TimeNs mapped = MonotonicNow();
      ToMsg(tile_, &tile_msg_);
      tiles_.Write(tile_msg_);
      ++figures_.published;
      ++figures_.window_frames;
      const TimeNs t1 = MonotonicNow();
      figures_.map_warp_ms.Add(ToSeconds(mapped - map_start) * 1e3);
      figures_.publish_ms.Add(ToSeconds(t1 - mapped) * 1e3);
      figures_.process_ms.Add(ToSeconds(t1 - t0) * 1e3);
      figures_.latency_ms.Add(ToSeconds(WallClockNow() - frame.trigger_stamp_ns) * 1e3);
    } catch (const std::exception& e) {
      ++figures_.bad_frames;
      uint64_t held = 0;
      if (bad_frame_log_.Allow(MonotonicNow(), &held)) LogWarn(kComponent, "frame dropped: ", e.what());
    }
    const TimeNs stamp = frame.trigger_stamp_ns;
    last_stamp_ = stamp;
    if (feature_slots_ && feature_slots_->Take(stamp, lockstep_ || !feature_worker_.Busy())) {
      if (lockstep_) {
        SendFeatures(frame);
      } else {
        feature_worker_.Post([this, f = std::move(frame)] { SendFeatures(f); });
      }
    }
    PublishProgress([&](NodeProgress& p) { p.stamp_ns = stamp; });
  }

  void PublishDiagnostics(const CaptureStatus& status, TimeNs now) {
    const double rate = figures_.window_frames / std::max(1e-9, ToSeconds(now - figures_.window_start));
    figures_.window_start = now;
    figures_.window_frames = 0;
    bool streaming = status.state == CaptureState::kStreaming || status.state == CaptureState::kFinished;
    std::string message = streaming ? "streaming" : ToString(status.state) + std::string(": ") + status.last_error;
    dds::DiagnosticValues v;
    if (frame_recorder_) {
      const FrameRecordingStats r = frame_recorder_->Stats();
      if (r.error && !frame_recording_failed_) LogError(kComponent, id_, ": frame recording stopped: ", *r.error);
      frame_recording_failed_ = r.error.has_value();
      if (r.error) streaming = false, message = "frame recording stopped: " + *r.error;
      v.Add("frames_recorded", r.recorded).Add("frames_record_dropped", r.dropped);
      frame_recorder_->Tick(last_stamp_);
    }
    const FrameFigures& f = figures_;
    v.Add("source_state", std::string(ToString(status.state)))
        .Add("frame_rate_hz", rate)
        .Add("tiles_published", f.published)
        .Add("frames_bad", f.bad_frames)
        .Add("frames_dropped", status.dropped_frames)
        .Add("frames_late", status.overruns)
        .Add("incomplete_buffers", status.incomplete_buffers)
        .Add("frames_unstamped", status.unstamped_frames)
        .Add("reconnects", status.reconnects)
        .Add("capture_ms", f.capture_ms)
        .Add("map_warp_ms", f.map_warp_ms)
        .Add("publish_ms", f.publish_ms)
        .Add("process_ms", f.process_ms)
        .Add("trigger_to_tile_ms", f.latency_ms)
        .Add("calibration_version", static_cast<uint64_t>(pipeline_.warp()->calibration().calibration_version))
        .Add("calibrations_rejected", rejected_calibrations_.load())
        .Add("feature_slots_skipped", feature_slots_ ? feature_slots_->skipped() : uint64_t{0});
    diagnostics_.Publish(WallClockNow(), streaming ? dds::Health::kOk : dds::Health::kWarn, message, v);
  }

  const Setup& setup_;
  const std::string id_;
  const bool lockstep_;
  const GroundGrid tile_grid_;
  dds::Participant participant_;
  dds::Writer<topics::GroundTiles> tiles_;
  dds::Writer<topics::CalibFeatures> features_;
  dds::DiagnosticsPublisher diagnostics_;
  dds::ProgressPublisher progress_publisher_;
  std::mutex progress_mutex_;
  NodeProgress progress_;  // calibration_version: the newest warp built; outputs: features sent
  std::optional<CalibrationFollower> follower_;
  std::mutex follower_mutex_;
  std::condition_variable calibration_changed_;
  CameraPipeline pipeline_;
  std::atomic<uint32_t> newest_version_{0};
  std::atomic<uint64_t> rejected_calibrations_{0};
  std::optional<FeatureSlots> feature_slots_;
  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<FrameRecorder> frame_recorder_;
  bool frame_recording_failed_ = false;
  const TimeNs diagnostics_period_;
  FrameFigures figures_;
  Throttle bad_frame_log_{kNsPerSecond};
  TimeNs last_stamp_ = 0;
  // Reused from frame to frame: their buffers keep their sizes, so a frame allocates nothing
  // until the write (camera_node/test/allocation_test.cc).
  GroundTile tile_;
  asparagus_msgs::msg::GroundTile tile_msg_;
  // Their jobs use the members above: destroyed (joined) before them.
  LatestJobWorker warp_builder_;
  LatestJobWorker feature_worker_;
  // Last: destroyed first, so that no callback runs on members already gone.
  std::optional<dds::Reader<topics::Calibration>> calibration_;
  std::optional<dds::Reader<topics::Progress>> calibrator_progress_;
  std::optional<dds::Reader<topics::Triggers>> triggers_;
};

int Run(const std::string& config_path) {
  const Setup setup = LoadSetup(config_path);
  dds::LoadProfiles(setup.node.dds(), config_path);
  CameraNode node(setup, config_path);
  return node.Run();
}

}  // namespace
}  // namespace asparagus::camera

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "camera_node", &asparagus::camera::Run);
}
