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

// The calibration of this camera in a RigCalibration message; nullopt when the message has none.
std::optional<CameraCalibration> FromMsg(const asparagus_msgs::msg::RigCalibration& msg, const std::string& id) {
  for (const auto& c : msg.cameras()) {
    if (c.camera_id() != id) continue;
    CameraCalibration cal;
    cal.camera_id = id;
    cal.model = ToCameraModel(c);
    cal.T_rig_cam = FromMsgPose(c.T_rig_cam());
    cal.calibration_version = msg.version();
    return cal;
  }
  return std::nullopt;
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

int Run(const std::string& config_path) {
  const Setup setup = LoadSetup(config_path);
  const std::string id = setup.node.camera_id();
  dds::LoadProfiles(setup.node.dds(), config_path);
  dds::Participant participant(setup.node.dds().domain_id(), "camera_node/" + id);
  // Lockstep: the writer keeps its last tiles for a restarted fusion_node (common/topics.h).
  dds::Writer<topics::GroundTiles> tiles(participant, setup.node.pacing() == config::LOCKSTEP
                                                          ? topics::GroundTilesLockstep::kProfile
                                                          : topics::GroundTiles::kProfile);
  dds::Writer<topics::CalibFeatures> features(participant);
  dds::DiagnosticsPublisher diagnostics(participant, "camera_node/" + id, id);

  const GroundGrid tile_grid = ToTileGrid(setup.rig.ground_region());
  config::MapOptions map_options = setup.node.map_options();
  // Unset: what the camera delivers (the rig camera's encoding; LINEAR when the rig does not say).
  if (!map_options.has_input_encoding())
    map_options.set_input_encoding(setup.camera->encoding() == config::SRGB ? config::SRGB : config::LINEAR);
  ProbabilityMapper mapper(setup.node.map_method(), map_options, setup.model ? &*setup.model : nullptr);
  CameraPipeline pipeline(std::move(mapper),
                          GroundWarp::Build(NominalCalibration(setup.rig, id), tile_grid, kMapBinning));

  const bool lockstep = setup.node.pacing() == config::LOCKSTEP;
  dds::ProgressPublisher progress_publisher(participant, "camera_node/" + id);
  std::mutex progress_mutex;
  NodeProgress progress;  // calibration_version: the newest warp built; outputs: features sent
  // Lockstep: a frame waits for the calibration the calibrator published. Its own mutex: a
  // progress published under progress_mutex is delivered to this process's progress reader on the
  // publishing thread, under the reader's lock, which that reader's callback holds too.
  std::optional<CalibrationFollower> follower;
  if (lockstep && !setup.node.calibrator_node().empty()) follower.emplace(setup.node.calibrator_node());
  std::mutex follower_mutex;
  std::condition_variable calibration_changed;
  auto publish_progress = [&](const std::function<void(NodeProgress&)>& update) {
    uint32_t held = 0;
    {
      std::lock_guard<std::mutex> lock(progress_mutex);
      update(progress);
      progress_publisher.Publish(progress);
      held = progress.calibration_version;
    }
    if (!follower) return;
    std::lock_guard<std::mutex> lock(follower_mutex);
    follower->OnHeld(held);
    calibration_changed.notify_all();
  };

  // A new calibration: its warp maps are built off the frame loop (in lockstep before the node
  // reports having it) and taken from the frame its calibration applies to.
  LatestJobWorker warp_builder;
  std::atomic<uint32_t> newest_version{0};
  std::atomic<uint64_t> rejected_calibrations{0};
  auto build_warp = [&](const CameraCalibration& cal, TimeNs apply_from) {
    pipeline.SetWarp(GroundWarp::Build(cal, tile_grid, kMapBinning), apply_from);
    LogInfo(kComponent, "calibration version ", cal.calibration_version, " ready, for frames from ", apply_from, " ns");
    publish_progress([&](NodeProgress& p) { p.calibration_version = cal.calibration_version; });
  };
  dds::Reader<topics::Calibration> calibration(participant, [&](const auto& msg, const auto&) {
    if (msg.version() <= newest_version.load()) return;
    std::optional<CameraCalibration> cal = FromMsg(msg, id);
    if (!cal) {
      rejected_calibrations += 1;
      LogWarn(kComponent, "calibration version ", msg.version(), " has no camera '", id, "': ignored");
      return;
    }
    newest_version = msg.version();
    const TimeNs apply_from = FromMsgTime(msg.apply_from());
    if (lockstep) return build_warp(*cal, apply_from);
    warp_builder.Post([&, cal = *cal, apply_from] { build_warp(cal, apply_from); });
  });

  std::optional<dds::Reader<topics::Progress>> calibrator_progress;
  if (follower) {
    calibrator_progress.emplace(participant, [&](const auto& msg, const auto&) {
      if (msg.node() != setup.node.calibrator_node()) return;
      std::lock_guard<std::mutex> lock(follower_mutex);
      follower->OnCalibratorProgress(msg.calibration_version());
      calibration_changed.notify_all();
    });
  }
  // False on a shutdown.
  auto await_calibration = [&] {
    std::unique_lock<std::mutex> lock(follower_mutex);
    TimeNs next_note = MonotonicNow() + 10 * kNsPerSecond;
    while (follower && !follower->MayProcess()) {
      if (ShutdownRequested()) return false;
      calibration_changed.wait_for(lock, std::chrono::milliseconds(100));
      if (MonotonicNow() >= next_note) {
        next_note += 10 * kNsPerSecond;
        LogInfo(kComponent, id, ": a frame waits for ", follower->Waiting());
      }
    }
    return true;
  };

  LatestJobWorker feature_worker;
  const config::CalibFeatureOptions& feature_options = setup.node.features();
  std::optional<FeatureSlots> feature_slots;
  if (setup.node.features_rate_hz() > 0) feature_slots.emplace(setup.node.features_rate_hz(), setup.rig.trigger_rate_hz());
  auto send_features = [&](const Frame& f) {
    cv::Mat grey;
    cv::cvtColor(DecodeRgb(f), grey, cv::COLOR_RGB2GRAY);
    features.Write(ToMsg(ExtractFeatures(grey, f.camera_id, f.trigger_stamp_ns, feature_options)));
    publish_progress([](NodeProgress& p) { ++p.outputs; });
  };

  std::unique_ptr<FrameSource> source =
      OpenFrameSource(*setup.camera, std::filesystem::path(setup.rig_path).parent_path().string(), lockstep);
  // A recording in lockstep hands a frame on once its trigger is announced, as a camera exposes
  // once the trigger source fires it (deploy/README.md, "Pacing").
  std::optional<dds::Reader<topics::Triggers>> triggers;
  if (source->PacedByRelease()) {
    triggers.emplace(participant, [&](const auto& msg, const auto&) { source->Release(FromMsgTime(msg.header().stamp())); });
  }
  std::unique_ptr<FrameRecorder> frame_recorder = OpenFrameRecorder(setup, config_path);
  bool frame_recording_failed = false;
  // The stages of a frame (issue 36's budget): trigger to frame in hand (capture and queue), map
  // and warp, tile conversion and write; and the whole.
  RecentPercentiles capture_ms(2048), map_warp_ms(2048), publish_ms(2048), process_ms(2048), latency_ms(2048);
  uint64_t published = 0, bad_frames = 0;
  Throttle bad_frame_log(kNsPerSecond);
  const TimeNs diagnostics_period = FromSeconds(1 / setup.node.diagnostics_rate_hz());
  TimeNs next_diagnostics = MonotonicNow();
  TimeNs window_start = MonotonicNow();
  uint64_t window_frames = 0;
  TimeNs last_stamp = 0;
  if (lockstep && !dds::WaitUntilMatched([&] { return tiles.MatchedReaders() >= 1; }, kComponent, "fusion's tile reader (lockstep)")) {
    return 0;
  }
  publish_progress([](NodeProgress&) {});
  LogInfo(kComponent, id, ": started (", setup.rig.camera_size(), " cameras in the rig)");

  // Reused from frame to frame: their buffers keep their sizes, so a frame allocates nothing
  // until the write (camera_node/test/allocation_test.cc).
  GroundTile tile;
  asparagus_msgs::msg::GroundTile tile_msg;
  while (!ShutdownRequested()) {
    std::optional<Frame> frame = source->Next(FromSeconds(0.1));
    const CaptureStatus status = source->Status();
    if (frame && !await_calibration()) break;
    if (frame) {
      const TimeNs t0 = MonotonicNow();
      capture_ms.Add(ToSeconds(WallClockNow() - frame->trigger_stamp_ns) * 1e3);
      // The frame as captured, before any processing (its cost counts in process_ms only).
      if (frame_recorder) frame_recorder->Record(*frame);
      try {
        const TimeNs map_start = MonotonicNow();
        pipeline.Process(*frame, &tile);
        const TimeNs mapped = MonotonicNow();
        ToMsg(tile, &tile_msg);
        tiles.Write(tile_msg);
        ++published;
        ++window_frames;
        const TimeNs t1 = MonotonicNow();
        map_warp_ms.Add(ToSeconds(mapped - map_start) * 1e3);
        publish_ms.Add(ToSeconds(t1 - mapped) * 1e3);
        process_ms.Add(ToSeconds(t1 - t0) * 1e3);
        latency_ms.Add(ToSeconds(WallClockNow() - frame->trigger_stamp_ns) * 1e3);
      } catch (const std::exception& e) {
        ++bad_frames;
        uint64_t held = 0;
        if (bad_frame_log.Allow(MonotonicNow(), &held)) LogWarn(kComponent, "frame dropped: ", e.what());
      }
      const TimeNs stamp = frame->trigger_stamp_ns;
      last_stamp = stamp;
      if (feature_slots && feature_slots->Take(stamp, lockstep || !feature_worker.Busy())) {
        if (lockstep) {
          send_features(*frame);
        } else {
          feature_worker.Post([&, f = std::move(*frame)] { send_features(f); });
        }
      }
      publish_progress([&](NodeProgress& p) { p.stamp_ns = stamp; });
    } else if (status.state == CaptureState::kFinished) {
      LogInfo(kComponent, id, ": source finished (dataset or recording) after ", published, " tiles");
      break;
    } else if (status.state == CaptureState::kFailed) {
      LogError(kComponent, id, ": capture failed: ", status.last_error);
      return 1;
    }
    const TimeNs now = MonotonicNow();
    if (now >= next_diagnostics) {
      next_diagnostics = now + diagnostics_period;
      const double rate = window_frames / std::max(1e-9, ToSeconds(now - window_start));
      window_start = now;
      window_frames = 0;
      bool streaming = status.state == CaptureState::kStreaming || status.state == CaptureState::kFinished;
      std::string message = streaming ? "streaming" : ToString(status.state) + std::string(": ") + status.last_error;
      dds::DiagnosticValues v;
      if (frame_recorder) {
        const FrameRecordingStats r = frame_recorder->Stats();
        if (r.error && !frame_recording_failed) LogError(kComponent, id, ": frame recording stopped: ", *r.error);
        frame_recording_failed = r.error.has_value();
        if (r.error) streaming = false, message = "frame recording stopped: " + *r.error;
        v.Add("frames_recorded", r.recorded).Add("frames_record_dropped", r.dropped);
        frame_recorder->Tick(last_stamp);
      }
      v.Add("source_state", std::string(ToString(status.state)))
          .Add("frame_rate_hz", rate)
          .Add("tiles_published", published)
          .Add("frames_bad", bad_frames)
          .Add("frames_dropped", status.dropped_frames)
          .Add("frames_late", status.overruns)
          .Add("incomplete_buffers", status.incomplete_buffers)
          .Add("frames_unstamped", status.unstamped_frames)
          .Add("reconnects", status.reconnects)
          .Add("capture_ms", capture_ms)
          .Add("map_warp_ms", map_warp_ms)
          .Add("publish_ms", publish_ms)
          .Add("process_ms", process_ms)
          .Add("trigger_to_tile_ms", latency_ms)
          .Add("calibration_version", static_cast<uint64_t>(pipeline.warp()->calibration().calibration_version))
          .Add("calibrations_rejected", rejected_calibrations.load())
          .Add("feature_slots_skipped", feature_slots ? feature_slots->skipped() : uint64_t{0});
      diagnostics.Publish(WallClockNow(), streaming ? dds::Health::kOk : dds::Health::kWarn, message, v);
    }
  }
  if (frame_recorder) {
    frame_recorder->Stop();
    const FrameRecordingStats r = frame_recorder->Stats();
    LogInfo(kComponent, id, ": frames recorded ", r.recorded, ", dropped ", r.dropped, r.error ? ", stopped: " + *r.error : "");
  }
  // Closing a camera that stopped answering can take Aravis about 12 s; the process is ending, so
  // the source is left to the operating system and the DDS entities are deleted cleanly below.
  (void)source.release();
  if (!dds::AwaitAcknowledgments(kNsPerSecond, progress_publisher, tiles, features)) {
    LogWarn(kComponent, id, ": a reader had not acknowledged every progress, tile or feature within 1 s of the end");
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::camera

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "camera_node", &asparagus::camera::Run);
}
