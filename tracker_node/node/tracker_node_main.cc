// tracker_node CONFIG: Kalman-tracks the hypotheses of each instant (rt/asparagus/hypotheses) with
// ego-motion from the fused ground image (rt/asparagus/ground_image) and the vehicle's odometry
// (rt/asparagus/odometry) when it is published; publishes the tracks (rt/asparagus/tracks) and
// each decision once (rt/asparagus/harvest_targets).
#include <algorithm>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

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
#include "common/topics.h"
#include "tracker_node/node/checkpoint_file.h"
#include "tracker_node/step_inputs.h"
#include "tracker_node/step_statistics.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {
namespace {

constexpr const char* kComponent = "tracker_node";
// How often the main loop looks at the shutdown flag when nothing else is due.
constexpr TimeNs kShutdownCheck = 20'000'000;

// A checkpoint of the node: the tracker, the counters, the progress and the step's targets.
proto::NodeCheckpoint MakeCheckpoint(const Tracker& tracker, const StepStatistics& statistics,
                                     const NodeProgress& progress, const std::vector<HarvestTarget>& step_targets) {
  proto::NodeCheckpoint checkpoint;
  checkpoint.set_format(kCheckpointFormat);
  *checkpoint.mutable_tracker() = tracker.Save();
  for (const HarvestTarget& t : step_targets) *checkpoint.add_last_step_targets() = ToProto(t);
  checkpoint.set_progress_stamp_ns(progress.stamp_ns);
  checkpoint.set_progress_inputs(progress.inputs);
  statistics.Save(&checkpoint);
  return checkpoint;
}

// The counters and the progress of a restored checkpoint; the targets of its last step, which may
// not have gone out, into *republish.
void Resume(const proto::NodeCheckpoint& checkpoint, StepStatistics* statistics, NodeProgress* progress,
            std::vector<HarvestTarget>* republish) {
  progress->stamp_ns = checkpoint.progress_stamp_ns();
  progress->inputs = checkpoint.progress_inputs();
  progress->outputs = checkpoint.targets();
  statistics->Restore(checkpoint);
  for (const proto::HarvestTarget& t : checkpoint.last_step_targets()) republish->push_back(FromProto(t));
}

using ImageMsg = topics::GroundImageForTracker::PubSubType::type;
using HypothesesMsg = topics::HypothesesForTracker::PubSubType::type;
using OdometryMsg = topics::OdometryForTracker::PubSubType::type;
using ProgressMsg = topics::Progress::PubSubType::type;

// The node: the tracker, its input join and its statistics wired to DDS, the checkpoint file and
// the clocks. Every member is under `mutex_` once the readers exist.
class TrackerNode {
 public:
  TrackerNode(const config::TrackerNodeConfig& config, const std::string& config_path, const config::Rig& rig,
              const TrackerOptions& options)
      : config_(config),
        options_(options),
        region_(ToGroundGrid(rig.ground_region())),
        tracker_(options),
        inputs_(config),
        participant_(config.dds().domain_id(), "tracker_node"),
        tracks_writer_(participant_),
        targets_writer_(participant_),
        diagnostics_(participant_, "tracker_node", "central"),
        progress_publisher_(participant_, "tracker_node"),
        checkpoint_path_(config.checkpoint_file().empty() ? ""
                                                          : ResolveConfigPath(config_path, config.checkpoint_file())) {}

  int Run() {
    RestoreCheckpoint();
    MakeReaders();
    if (config_.pacing() == config::LOCKSTEP && !WaitForWriters()) return 0;
    MainLoop();
    dds::AwaitAcknowledgmentsAtTheEnd(kComponent, "progress, target or track", progress_publisher_, targets_writer_,
                                      tracks_writer_);
    return 0;
  }

 private:
  // Before the readers exist: the checkpoint file's tracker, counters and progress, and the last
  // step's targets out again. The consumer keeps the ids it has (deploy/README.md): one it already
  // received is dropped.
  void RestoreCheckpoint() {
    if (checkpoint_path_.empty()) return;
    loaded_ = RestoreTracker(checkpoint_path_, config_.checkpoint_max_age_s(), WallClockNow(), &tracker_);
    std::vector<HarvestTarget> republish;
    if (loaded_.checkpoint) {
      restored_ = true;
      Resume(*loaded_.checkpoint, &statistics_, &progress_, &republish);
      loaded_.checkpoint.reset();
      inputs_.SkipThrough(progress_.stamp_ns);
      LogInfo(kComponent, "restored the checkpoint ", checkpoint_path_, ": instant ", progress_.stamp_ns, " ns, ",
              progress_.inputs, " instants, ", statistics_.counters().targets, " targets; the last step's ",
              republish.size(), " target(s) go out again");
    } else if (!loaded_.problem.empty()) {
      LogWarn(kComponent, "checkpoint unusable, starting empty: ", loaded_.problem);
    } else {
      LogInfo(kComponent, "no checkpoint ", checkpoint_path_, ": starting empty");
    }
    // Lockstep writes after every instant: however fast it runs, a restart finds every instant since
    // the file's in the writers' history.
    const double interval_s = config_.pacing() == config::LOCKSTEP ? 0 : config_.checkpoint_min_interval_s();
    checkpoint_writer_.emplace(checkpoint_path_, std::chrono::nanoseconds(FromSeconds(interval_s)));
    republished_ = republish.size();
    for (const HarvestTarget& t : republish) targets_writer_.Write(ToMsg(t));
  }

  // Each callback joins its sample under `mutex_` and steps the instants that become ready.
  void MakeReaders() {
    image_reader_.emplace(participant_, [this](const ImageMsg& msg, const dds::fdds::SampleInfo&) { OnImage(msg); });
    hypotheses_reader_.emplace(participant_, [this](const HypothesesMsg& msg, const dds::fdds::SampleInfo& info) {
      OnHypotheses(msg, info);
    });
    odometry_reader_.emplace(participant_, [this](const OdometryMsg& msg, const dds::fdds::SampleInfo& info) {
      std::lock_guard<std::mutex> lock(mutex_);
      std::vector<StepInput> ready;
      const uint64_t sequence = static_cast<uint64_t>(info.sample_identity.sequence_number().to64long());
      inputs_.AddOdometry(FromMsg(msg), sequence, &ready);
      StepAll(std::move(ready));
    });
    // It does not wait for mutex_: a step publishes the tracker's own progress under mutex_, and
    // Fast DDS delivers that to this reader on the publishing thread, under the reader's lock, which
    // this callback holds. So it leaves the odometry's progress for mutex_'s holder (StepAll) or the
    // main loop's next wake (at most kShutdownCheck later).
    progress_reader_.emplace(participant_, [this](const ProgressMsg& msg, const dds::fdds::SampleInfo&) {
      if (msg.node() != config_.odometry_node()) return;
      {
        std::lock_guard<std::mutex> stash(odometry_progress_mutex_);
        odometry_progress_ = OdometryProgress{FromMsgTime(msg.header().stamp()), msg.outputs()};
      }
      std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
      if (lock.owns_lock()) StepAll({});
    });
  }

  void OnImage(const ImageMsg& msg) {
    std::optional<GroundImage> image = FromMsg(msg, region_);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!image) {
      statistics_.RecordBadImage();
      return;
    }
    std::vector<StepInput> ready;
    inputs_.AddImage(std::move(*image), MonotonicNow(), &ready);
    StepAll(std::move(ready));
    sleep_.WakeIfSooner(inputs_.NextPoll());
  }

  void OnHypotheses(const HypothesesMsg& msg, const dds::fdds::SampleInfo& info) {
    const TimeNs stamp = FromMsgTime(msg.header().stamp());
    std::lock_guard<std::mutex> lock(mutex_);
    statistics_.RecordTransfer(info.source_timestamp.to_ns(), info.reception_timestamp.to_ns());
    std::vector<StepInput> ready;
    HypothesisArray hypotheses = asparagus::FromMsg(msg);
    inputs_.AddHypotheses(stamp, std::move(hypotheses.hypotheses), hypotheses.ground_image_published, MonotonicNow(),
                          &ready);
    StepAll(std::move(ready));
    sleep_.WakeIfSooner(inputs_.NextPoll());
  }

  bool WaitForWriters() {
    return dds::WaitUntilMatched(
        [&] {
          return hypotheses_reader_->MatchedWriters() >= 1 && image_reader_->MatchedWriters() >= 1 &&
                 (config_.odometry_node().empty() || odometry_reader_->MatchedWriters() >= 1);
        },
        kComponent, "the writers of hypotheses, ground images and odometry (lockstep)");
  }

  // Under mutex_: `ready`, then what the odometry's progress left by the progress reader makes ready.
  void StepAll(std::vector<StepInput> ready) {
    std::optional<OdometryProgress> odometry;
    {
      std::lock_guard<std::mutex> stash(odometry_progress_mutex_);
      odometry.swap(odometry_progress_);
    }
    if (odometry) inputs_.OdometryPublishedThrough(odometry->stamp, odometry->samples, &ready);
    for (const StepInput& input : ready) Step(input);
  }

  // Under `mutex_`: the step of one instant, its checkpoint, its targets, tracks and progress.
  void Step(const StepInput& input) {
    std::vector<HarvestTarget> decided;
    std::optional<TrackArray> track_array;
    try {
      const TimeNs t0 = MonotonicNow();
      StepResult result = tracker_.Step(input);
      statistics_.Record(input, result, MonotonicNow() - t0);
      decided = std::move(result.targets);
      track_array = TrackArray{result.stamp, result.T_field_rig, std::move(result.tracks)};
    } catch (const std::exception& e) {
      statistics_.RecordFailure(input);
      uint64_t held = 0;
      if (warn_log_.Allow(MonotonicNow(), &held)) LogWarn(kComponent, "hypotheses dropped: ", e.what());
    }
    progress_.stamp_ns = input.stamp;
    ++progress_.inputs;
    progress_.outputs = statistics_.counters().targets;
    // Handed over before the targets go out, written after (at most checkpoint_min_interval_s
    // later): a node killed before the write lands restores an older checkpoint and steps the
    // instants since again (the writers' history resends them), and their targets go out again
    // with the same ids, which the consumer drops.
    if (checkpoint_writer_) checkpoint_writer_->Submit(MakeCheckpoint(tracker_, statistics_, progress_, decided));
    for (const HarvestTarget& t : decided) {
      targets_writer_.Write(ToMsg(t));
      statistics_.RecordTargetOut(t, WallClockNow());
    }
    if (track_array) tracks_writer_.Write(ToMsg(*track_array));
    progress_publisher_.Publish(progress_);
  }

  // From the first progress on: steps the instants whose image wait ran out, says why a stalled run
  // waits, and publishes the diagnostics, until shutdown.
  void MainLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    progress_publisher_.Publish(progress_);
    LogInfo(kComponent, "started: harvest window ", options_.rig.harvest_min_m, "-", options_.rig.harvest_max_m,
            " m, cutter at x = ", options_.rig.cutter_x_m, " m");
    const TimeNs diagnostics_period = FromSeconds(1 / config_.diagnostics_rate_hz());
    TimeNs next_diagnostics = MonotonicNow();
    last_step_seen_ = MonotonicNow();
    while (!WaitForShutdown(std::chrono::nanoseconds(0))) {
      // Until the image wait's end, the diagnostics, or the shutdown flag's next look (a signal
      // cannot wake the sleep), whichever comes first.
      TimeNs until = std::min(next_diagnostics, MonotonicNow() + kShutdownCheck);
      if (const std::optional<TimeNs> due = inputs_.NextPoll()) until = std::min(until, *due);
      sleep_.Until(lock, until);
      const TimeNs now = MonotonicNow();
      std::vector<StepInput> ready;
      inputs_.Poll(now, &ready);
      StepAll(std::move(ready));
      LogIfStalled(now);
      if (now < next_diagnostics) continue;
      next_diagnostics = now + diagnostics_period;
      PublishDiagnostics();
    }
  }

  // A lockstep run that stalls says why here (the trigger source, only after its timeout).
  void LogIfStalled(TimeNs now) {
    if (progress_.inputs != steps_seen_) {
      steps_seen_ = progress_.inputs;
      last_step_seen_ = now;
    } else if (now - last_step_seen_ > 5 * kNsPerSecond) {
      last_step_seen_ = now;
      if (const std::string waiting = inputs_.Waiting(); !waiting.empty()) LogInfo(kComponent, "for 5 s: ", waiting);
    }
  }

  void PublishDiagnostics() {
    const CheckpointWriter::Stats written = checkpoint_writer_ ? checkpoint_writer_->stats() : CheckpointWriter::Stats{};
    const std::string& checkpoint_problem = written.problem.empty() ? loaded_.problem : written.problem;
    if (written.failures > failures_logged_) {
      failures_logged_ = written.failures;
      LogWarn(kComponent, "checkpoint not written (", written.failures, " times): ", written.problem);
    }
    const StepCounters& counters = statistics_.counters();
    const uint64_t bad_images = statistics_.bad_images();
    const auto& [flow_used, odometry_used, odometry_rejected, predicted, flow_failed, last_flow_failure] =
        statistics_.motion();
    const auto& [hypotheses_transfer_ms, step_ms, trigger_to_target_ms, flow_patches, flow_tracked, flow_inliers,
                 flow_sigma_mm, flow_minus_odometry_mm] = statistics_.figures();
    dds::DiagnosticValues v;
    v.Add("steps", counters.steps)
        .Add("steps_with_image", counters.with_image)
        .Add("steps_failed", counters.failed_steps)
        .Add("hypotheses_late", inputs_.late_hypotheses())
        .Add("inputs_replayed", inputs_.replayed_inputs())
        .Add("inputs_waiting", inputs_.Waiting())
        .Add("images_bad", bad_images)
        .Add("images_unused", inputs_.unused_images())
        .Add("targets", counters.targets)
        .Add("targets_harvest", counters.decisions[1])
        .Add("targets_discard", counters.decisions[2])
        .Add("targets_leave", counters.decisions[3])
        .Add("motion_from_flow", flow_used)
        .Add("motion_from_odometry", odometry_used)
        .Add("odometry_rejected", odometry_rejected)
        .Add("motion_predicted", predicted)
        .Add("flow_failed", flow_failed)
        .Add("flow_last_failure", last_flow_failure)
        .Add("flow_patches", flow_patches)
        .Add("flow_tracked", flow_tracked)
        .Add("flow_inliers", flow_inliers)
        .Add("flow_sigma_mm", flow_sigma_mm)
        .Add("flow_minus_odometry_mm", flow_minus_odometry_mm)
        .Add("hypotheses_transfer_ms", hypotheses_transfer_ms)
        .Add("step_ms", step_ms)
        .Add("trigger_to_target_ms", trigger_to_target_ms)
        .Add("checkpoint_file", checkpoint_path_)
        .Add("checkpoint_restored", static_cast<uint64_t>(restored_))
        .Add("checkpoint_problem", checkpoint_problem)
        .Add("checkpoint_write_failures", written.failures)
        .Add("checkpoint_writes_replaced", written.replaced)
        .Add("checkpoint_write_ms", written.write_ms)
        .Add("targets_republished", republished_);
    const bool warn = counters.failed_steps > 0 || !checkpoint_problem.empty();
    diagnostics_.Publish(WallClockNow(), warn ? dds::Health::kWarn : dds::Health::kOk, "tracking", v);
  }

  const config::TrackerNodeConfig& config_;
  const TrackerOptions& options_;
  const GroundGrid region_;
  struct OdometryProgress {
    TimeNs stamp;
    uint64_t samples;
  };
  std::mutex odometry_progress_mutex_;  // the newest progress of the odometry source, not yet taken
  std::optional<OdometryProgress> odometry_progress_;
  std::mutex mutex_;  // everything below, once the readers exist
  Tracker tracker_;
  StepInputs inputs_;
  // The main loop sleeps until its next deadline (issue 36: a 1 ms poll cost ~1.5 ms CPU per
  // lockstep step); a callback whose instant brings the image wait's end forward wakes it.
  DeadlineSleep sleep_;
  StepStatistics statistics_;
  NodeProgress progress_;
  Throttle warn_log_{kNsPerSecond};
  dds::Participant participant_;
  dds::Writer<topics::Tracks> tracks_writer_;
  dds::Writer<topics::HarvestTargets> targets_writer_;
  dds::DiagnosticsPublisher diagnostics_;
  dds::ProgressPublisher progress_publisher_;
  const std::string checkpoint_path_;
  LoadedCheckpoint loaded_;
  bool restored_ = false;
  uint64_t republished_ = 0;  // the last step's targets sent again at the start
  std::optional<CheckpointWriter> checkpoint_writer_;
  uint64_t steps_seen_ = 0, failures_logged_ = 0;
  TimeNs last_step_seen_ = 0;
  // Last: destroyed first, so that no callback runs on members already gone.
  std::optional<dds::Reader<topics::GroundImageForTracker>> image_reader_;
  std::optional<dds::Reader<topics::HypothesesForTracker>> hypotheses_reader_;
  std::optional<dds::Reader<topics::OdometryForTracker>> odometry_reader_;
  std::optional<dds::Reader<topics::Progress>> progress_reader_;
};

int Run(const std::string& config_path) {
  const auto config = LoadConfig<config::TrackerNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  const TrackerOptions options = ToTrackerOptions(config, rig);
  if (const std::string problems = options.Problems(); !problems.empty()) {
    throw ConfigError(config_path + ": " + problems + "\n");
  }
  dds::LoadProfiles(config.dds(), config_path);
  // OpenCV's own threads off: the flow's LK and filters split over TBB workers cost ~1 ms CPU per
  // step in thread hand-over and spinning (issue 36, perf on lockstep lab 1) for a step that
  // fusion and the cameras already share the cores with. Results are the same either way.
  cv::setNumThreads(0);
  TrackerNode node(config, config_path, rig, options);
  return node.Run();
}

}  // namespace
}  // namespace asparagus::tracker

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "tracker_node", &asparagus::tracker::Run);
}
