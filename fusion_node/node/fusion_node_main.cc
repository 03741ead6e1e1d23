// fusion_node CONFIG: groups the cameras' tiles of each trigger instant (rt/asparagus/ground_tiles),
// finds spear hypotheses with the fusion library and publishes them (rt/asparagus/hypotheses), with
// the fused ground image (rt/asparagus/ground_image) and diagnostics (rt/diagnostics).
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>

#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/deadline_sleep.h"
#include "common/diagnostics.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/stats.h"
#include "common/topics.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/hypotheses.h"
#include "fusion_node/node/state_file.h"
#include "fusion_node/run_state.h"
#include "fusion_node/stage_figures.h"
#include "fusion_node/tile_sync.h"

namespace asparagus::fusion {
namespace {

constexpr const char* kComponent = "fusion_node";
// How often the main loop looks at the shutdown flag when nothing else is due.
constexpr TimeNs kShutdownCheck = 20'000'000;

// The contract of an instant's result: its hypotheses as the tracker takes them.
HypothesisArray ToContract(const FusionResult& result, const Instant& instant, bool image_published) {
  HypothesisArray a;
  a.trigger_stamp_ns = result.stamp_ns;
  for (const GroundTile& t : instant.tiles) {
    a.camera_ids.push_back(t.camera_id);
    a.calibration_version = std::max(a.calibration_version, t.calibration_version);
  }
  a.hypotheses.assign(result.hypotheses.begin(), result.hypotheses.end());
  a.ground_image_published = image_published;
  return a;
}

// A restarted node's run state taken back: the instants it published are skipped when their tiles
// come again, the calibrations it accepted still hold, and its image schedule and progress go on.
RunState Resume(const config::FusionNodeConfig& config, const std::vector<std::string>& camera_ids,
                TileSynchroniser* sync, ImageSchedule* images, NodeProgress* progress) {
  if (!config.has_state_file()) return {};
  const LoadedState loaded = LoadState(config.state_file(), camera_ids, config.state_max_age_s());
  if (!loaded.problem.empty()) LogWarn(kComponent, "starting afresh: ", loaded.problem);
  if (!loaded.state) return {};
  const RunState& state = *loaded.state;
  LogInfo(kComponent, "resumed from the state file: ", state.outputs, " instants published, through ",
          state.published_through_ns, " ns; calibration version ", state.calibration_version);
  sync->SkipThrough(state.published_through_ns);
  for (const auto& [camera, versions] : state.calibrations) {
    for (uint32_t v : versions) sync->AcceptCalibrationVersion(camera, v);
  }
  images->set_next_ns(state.next_image_stamp_ns);
  progress->stamp_ns = state.published_through_ns;
  progress->outputs = state.outputs;
  progress->calibration_version = state.calibration_version;
  return state;
}

// The run state after an instant or a calibration, to the state file (when there is one).
void SaveState(const config::FusionNodeConfig& config, const std::vector<std::string>& camera_ids,
               const NodeProgress& progress, const ImageSchedule& images, RunState* state, Throttle* log) {
  if (!config.has_state_file()) return;
  state->outputs = progress.outputs;
  state->published_through_ns = progress.stamp_ns;
  state->calibration_version = progress.calibration_version;
  state->next_image_stamp_ns = images.next_ns();
  const std::string problem = WriteState(config.state_file(), SerializeRunState(*state, camera_ids));
  uint64_t held = 0;
  if (!problem.empty() && log->Allow(MonotonicNow(), &held)) LogWarn(kComponent, "state not saved: ", problem);
}

void PublishDiagnostics(const TileSynchroniser& sync, StageFigures& f, dds::DiagnosticsPublisher& diagnostics) {
  const SyncCounters& c = sync.counters();
  dds::DiagnosticValues v;
  v.Add("instants", f.instants)
      .Add("instants_degraded", c.instants_degraded)
      .Add("hypotheses", f.hypotheses)
      .Add("tiles_accepted", c.accepted)
      .Add("tiles_dropped", c.dropped())
      .Add("tiles_late", c.late)
      .Add("tiles_duplicate", c.duplicate)
      .Add("tiles_out_of_order", c.out_of_order)
      .Add("tiles_unknown_camera", c.unknown_camera)
      .Add("tiles_wrong_size", c.wrong_size)
      .Add("tiles_bad_geometry", c.bad_geometry)
      .Add("tiles_unknown_calibration", c.unknown_calibration)
      .Add("tiles_replayed", c.replayed)
      .Add("tile_transfer_ms", f.tile_transfer_ms)
      .Add("wait_ms", f.wait_ms)
      .Add("sync_wait_ms", ToSeconds(sync.wait_ns()) * 1e3)
      .Add("fuse_ms", f.fuse_ms)
      .Add("trigger_to_hypotheses_ms", f.trigger_to_hypotheses_ms);
  const bool is_degraded = f.degraded > 0 && !f.last_missing.empty() && c.instants_degraded > 0;
  diagnostics.Publish(WallClockNow(), is_degraded ? dds::Health::kWarn : dds::Health::kOk,
                      is_degraded ? "degraded: last missing camera(s) " + f.last_missing : "fusing", v);
  f.last_missing.clear();
}

using TileMsg = topics::GroundTiles::PubSubType::type;
using TriggerMsg = topics::Triggers::PubSubType::type;
using CalibrationMsg = topics::Calibration::PubSubType::type;

// The node: the synchroniser and the hypothesis finder wired to DDS, the state file and the
// clocks. Every member is under `mutex_` once the readers exist.
class FusionNode {
 public:
  FusionNode(const config::FusionNodeConfig& config, const config::Rig& rig, const SyncOptions& sync_options,
             const HypothesisOptions& hypothesis_options)
      : config_(config),
        sync_options_(sync_options),
        image_period_(config.ground_image_rate_hz() > 0 ? FromSeconds(1 / config.ground_image_rate_hz()) : -1),
        sync_(sync_options),
        region_(ToGroundGrid(rig.ground_region())),
        finder_(hypothesis_options, region_),
        participant_(config.dds().domain_id(), "fusion_node"),
        hypotheses_writer_(participant_),
        image_writer_(participant_),
        diagnostics_(participant_, "fusion_node", "central"),
        progress_publisher_(participant_, "fusion_node"),
        image_schedule_(image_period_),
        // What a restart needs (fusion_node/README.md, "Crash survival").
        state_(Resume(config, sync_options.camera_ids, &sync_, &image_schedule_, &progress_)) {}

  int Run() {
    MakeReaders();
    if (config_.pacing() == config::LOCKSTEP && !WaitForPeers()) return 0;
    MainLoop();
    dds::AwaitAcknowledgmentsAtTheEnd(kComponent, "progress, hypothesis or image", progress_publisher_,
                                      hypotheses_writer_, image_writer_);
    return 0;
  }

 private:
  void MakeReaders() {
    // Lockstep: the camera writers' history for a restart; realtime: the transport file's tiles.
    const char* tiles_profile = config_.pacing() == config::LOCKSTEP ? topics::GroundTilesForFusion::kProfile
                                                                     : topics::GroundTiles::kProfile;
    tiles_.emplace(
        participant_,
        [this](const TileMsg& msg, const dds::fdds::SampleInfo& info) {
          GroundTile tile = FromMsg(msg);  // copies the sample's bytes: the synchroniser keeps the tile
          std::lock_guard<std::mutex> lock(mutex_);
          figures_.tile_transfer_ms.Add(
              ToSeconds(info.reception_timestamp.to_ns() - info.source_timestamp.to_ns()) * 1e3);
          Publish(sync_.Add(std::move(tile), MonotonicNow()));
          sleep_.WakeIfSooner(sync_.NextPoll());
        },
        tiles_profile);
    triggers_.emplace(participant_, [this](const TriggerMsg& msg, const dds::fdds::SampleInfo&) {
      std::lock_guard<std::mutex> lock(mutex_);
      Publish(sync_.Expect(FromMsgTime(msg.header().stamp()), msg.camera_ids()));
    });
    calibration_.emplace(participant_,
                         [this](const CalibrationMsg& msg, const dds::fdds::SampleInfo&) { OnCalibration(msg); });
  }

  // A malformed calibration throws before anything is accepted (dds::Reader logs it).
  void OnCalibration(const CalibrationMsg& msg) {
    const RigCalibration calibration = FromMsg(msg);
    const uint32_t version = calibration.version;
    std::lock_guard<std::mutex> lock(mutex_);
    for (const CameraCalibration& c : calibration.cameras) {
      sync_.AcceptCalibrationVersion(c.camera_id, version);
      if (version != 0) state_.calibrations[c.camera_id].insert(version);
    }
    LogInfo(kComponent, "accepting calibration version ", version);
    progress_.calibration_version = std::max(progress_.calibration_version, version);
    SaveRunState();
    progress_publisher_.Publish(progress_);
  }

  bool WaitForPeers() {
    const int cameras = static_cast<int>(sync_options_.camera_ids.size());
    return dds::WaitUntilMatched(
        [&] {
          return tiles_->MatchedWriters() >= cameras && triggers_->MatchedWriters() >= 1 &&
                 hypotheses_writer_.MatchedReaders() >= 1 &&
                 (image_period_ <= 0 || image_writer_.MatchedReaders() >= 1);
        },
        kComponent, "every camera's tile writer, the trigger source and the tracker's readers (lockstep)");
  }

  void SaveRunState() { SaveState(config_, sync_options_.camera_ids, progress_, image_schedule_, &state_, &state_log_); }

  // Under `mutex_`: fuses the ready instants and publishes them.
  void Publish(std::vector<Instant> ready) {
    for (const Instant& instant : ready) {
      const TimeNs fuse_start = MonotonicNow();
      FusionResult result = finder_.Find(instant);
      const TimeNs fuse_end = MonotonicNow();
      // The image first: the tracker steps on the hypotheses, waiting for their instant's image when
      // they say it was sent.
      const bool send_image = image_schedule_.Take(instant.stamp_ns, !result.fused_image.empty());
      if (send_image) {
        // Through the message kept from one instant to the next: its pixels keep their capacity.
        ToMsg(GroundImage{result.fused_image, region_, instant.stamp_ns}, &image_msg_);
        image_writer_.Write(image_msg_);
      }
      hypotheses_writer_.Write(ToMsg(ToContract(result, instant, send_image)));
      progress_.stamp_ns = instant.stamp_ns;
      ++progress_.outputs;
      // Saved once the instant is out: a kill just before the save sends it again, the same
      // bytes, which the tracker drops as a duplicate; a save before the writes could lose it.
      SaveRunState();
      progress_publisher_.Publish(progress_);
      figures_.AddInstant(instant, result, fuse_start, fuse_end, WallClockNow());
    }
    const uint64_t dropped = sync_.counters().dropped();
    uint64_t held = 0;
    if (dropped > dropped_logged_ && drop_log_.Allow(MonotonicNow(), &held)) {
      LogWarn(kComponent, "tile dropped: ", sync_.last_problem(), " (", dropped - dropped_logged_, " since last report)");
      dropped_logged_ = dropped;
    }
  }

  // From the first progress on, instants whose wait ran out are fused here, woken at the wait's
  // end, for the diagnostics, or to look at the shutdown flag (a signal cannot wake the sleep).
  void MainLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    progress_publisher_.Publish(progress_);
    LogInfo(kComponent, "started: ", sync_options_.camera_ids.size(), " cameras, tiles on a grid of ",
            sync_options_.region.width_px, "x", sync_options_.region.height_px, " px");
    const TimeNs diagnostics_period = FromSeconds(1 / config_.diagnostics_rate_hz());
    TimeNs next_diagnostics = MonotonicNow();
    while (!WaitForShutdown(std::chrono::nanoseconds(0))) {
      TimeNs until = std::min(next_diagnostics, MonotonicNow() + kShutdownCheck);
      if (const std::optional<TimeNs> due = sync_.NextPoll()) until = std::min(until, *due);
      sleep_.Until(lock, until);
      Publish(sync_.Poll(MonotonicNow()));
      const TimeNs now = MonotonicNow();
      if (now < next_diagnostics) continue;
      next_diagnostics = now + diagnostics_period;
      PublishDiagnostics(sync_, figures_, diagnostics_);
    }
  }

  const config::FusionNodeConfig& config_;
  const SyncOptions& sync_options_;
  const TimeNs image_period_;  // of the fused image; <= 0: none is sent
  std::mutex mutex_;           // everything below, once the readers exist
  TileSynchroniser sync_;
  // The main loop sleeps until its next deadline (issue 36: a 1 ms poll costs CPU at every
  // wake-up); a tile whose instant brings the wait's end forward wakes it.
  DeadlineSleep sleep_;
  const GroundGrid region_;  // the rig's ground region: the fused image's grid
  HypothesisFinder finder_;
  StageFigures figures_;
  Throttle drop_log_{kNsPerSecond};
  uint64_t dropped_logged_ = 0;
  dds::Participant participant_;
  dds::Writer<topics::Hypotheses> hypotheses_writer_;
  dds::Writer<topics::GroundImage> image_writer_;
  dds::DiagnosticsPublisher diagnostics_;
  dds::ProgressPublisher progress_publisher_;
  NodeProgress progress_;
  ImageSchedule image_schedule_;
  RunState state_;
  Throttle state_log_{kNsPerSecond};
  sensor_msgs::msg::Image image_msg_;  // reused from one instant to the next (Publish)
  // Last: destroyed first, so that no callback runs on members already gone.
  std::optional<dds::Reader<topics::GroundTiles>> tiles_;
  std::optional<dds::Reader<topics::Triggers>> triggers_;
  std::optional<dds::Reader<topics::Calibration>> calibration_;
};

int Run(const std::string& config_path) {
  // OpenCV's own threads off (as tracker_node): a TBB worker beside the fusing thread cost ~5% of
  // the process in hand-over and spinning, for resizes of a few hundred microseconds (issue 36, perf
  // on lockstep lab 1). Results are the same either way.
  cv::setNumThreads(0);
  const auto config = LoadConfig<config::FusionNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  dds::LoadProfiles(config.dds(), config_path);
  const SyncOptions sync_options = ToSyncOptions(config, rig);
  HypothesisOptions hypothesis_options = ToHypothesisOptions(config.hypotheses());
  hypothesis_options.fused_image = config.ground_image_rate_hz() > 0;
  FusionNode node(config, rig, sync_options, hypothesis_options);
  return node.Run();
}

}  // namespace
}  // namespace asparagus::fusion

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "fusion_node", &asparagus::fusion::Run);
}
