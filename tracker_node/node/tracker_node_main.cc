// tracker_node CONFIG: Kalman-tracks the hypotheses of each instant (rt/asparagus/hypotheses) with
// ego-motion from the fused ground image (rt/asparagus/ground_image) and the vehicle's odometry
// (rt/asparagus/odometry) when it is published; publishes the tracks (rt/asparagus/tracks) and
// each decision once (rt/asparagus/harvest_targets).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>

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
#include "common/stats.h"
#include "common/topics.h"
#include "tracker_node/node/checkpoint_file.h"
#include "tracker_node/step_inputs.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {
namespace {

constexpr const char* kComponent = "tracker_node";
// How often the main loop looks at the shutdown flag when nothing else is due.
constexpr TimeNs kShutdownCheck = 20'000'000;

std::optional<GroundImage> FromMsg(const sensor_msgs::msg::Image& m, const GroundGrid& region) {
  if (m.encoding() != "mono8" || m.width() != static_cast<uint32_t>(region.width_px) ||
      m.height() != static_cast<uint32_t>(region.height_px) || m.step() != m.width() ||
      m.data().size() != static_cast<size_t>(m.step()) * m.height()) {
    return std::nullopt;
  }
  GroundImage g;
  g.grid = region;
  g.image = cv::Mat(static_cast<int>(m.height()), static_cast<int>(m.width()), CV_8UC1,
                    const_cast<uint8_t*>(m.data().data()))
                .clone();
  return g;
}

Odometry FromMsg(const geometry_msgs::msg::TwistWithCovarianceStamped& m) {
  Odometry o;
  o.velocity_m_s = {m.twist().twist().linear().x(), m.twist().twist().linear().y()};
  const auto& c = m.twist().covariance();
  o.velocity_covariance << c[0], c[1], c[6], c[7];
  o.yaw_rate_rad_s = m.twist().twist().angular().z();
  o.yaw_rate_variance = c[35];
  return o;
}

// What the node counts, kept in its checkpoint so that a restarted node reports on.
struct Counters {
  uint64_t steps = 0, targets = 0, failed_steps = 0, with_image = 0;
  uint64_t decisions[4] = {0, 0, 0, 0};
};

// A checkpoint of the node: the tracker, the counters, the progress and the step's targets.
proto::NodeCheckpoint MakeCheckpoint(const Tracker& tracker, const Counters& c, const NodeProgress& progress,
                                     const std::vector<HarvestTarget>& step_targets) {
  proto::NodeCheckpoint checkpoint;
  checkpoint.set_format(kCheckpointFormat);
  *checkpoint.mutable_tracker() = tracker.Save();
  for (const HarvestTarget& t : step_targets) *checkpoint.add_last_step_targets() = ToProto(t);
  checkpoint.set_progress_stamp_ns(progress.stamp_ns);
  checkpoint.set_progress_inputs(progress.inputs);
  checkpoint.set_steps(c.steps);
  checkpoint.set_targets(c.targets);
  for (uint64_t d : c.decisions) checkpoint.add_decisions(d);
  checkpoint.set_steps_with_image(c.with_image);
  checkpoint.set_steps_failed(c.failed_steps);
  return checkpoint;
}

// The counters and the progress of a restored checkpoint; the targets of its last step, which may
// not have gone out, into *republish.
void Resume(const proto::NodeCheckpoint& checkpoint, Counters* c, NodeProgress* progress,
            std::vector<HarvestTarget>* republish) {
  progress->stamp_ns = checkpoint.progress_stamp_ns();
  progress->inputs = checkpoint.progress_inputs();
  progress->outputs = checkpoint.targets();
  c->steps = checkpoint.steps();
  c->targets = checkpoint.targets();
  for (int i = 0; i < 4 && i < checkpoint.decisions_size(); ++i) c->decisions[i] = checkpoint.decisions(i);
  c->with_image = checkpoint.steps_with_image();
  c->failed_steps = checkpoint.steps_failed();
  for (const proto::HarvestTarget& t : checkpoint.last_step_targets()) republish->push_back(FromProto(t));
}

int Run(const std::string& config_path) {
  const auto config = LoadConfig<config::TrackerNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  const TrackerOptions options = ToTrackerOptions(config, rig);
  if (const std::string problems = options.Problems(); !problems.empty()) {
    throw ConfigError(config_path + ": " + problems + "\n");
  }
  dds::LoadProfiles(config.dds(), config_path);
  const GroundGrid region = ToGroundGrid(rig.ground_region());
  // OpenCV's own threads off: the flow's LK and filters split over TBB workers cost ~1 ms CPU per
  // step in thread hand-over and spinning (issue 36, perf on lockstep lab 1) for a step that
  // fusion and the cameras already share the cores with. Results are the same either way.
  cv::setNumThreads(0);

  std::mutex mutex;  // everything below
  Tracker tracker(options);
  StepInputs inputs(config);
  // The main loop sleeps until its next deadline (issue 36: a 1 ms poll cost ~1.5 ms CPU per
  // lockstep step); a callback whose instant brings the image wait's end forward wakes it.
  DeadlineSleep sleep;
  Counters counters;
  uint64_t bad_images = 0;
  // The hypotheses' DDS transfer (source stamp to reception; issue 36's budget), the step, and
  // trigger to target.
  RecentPercentiles hypotheses_transfer_ms(2048), step_ms(2048), trigger_to_target_ms(1024);
  // The ego-motion's health: which source moved the tracks, and how well the flow held.
  uint64_t flow_used = 0, odometry_used = 0, odometry_rejected = 0, predicted = 0, flow_failed = 0;
  RecentPercentiles flow_patches(512), flow_tracked(512), flow_inliers(512), flow_sigma_mm(512), flow_vs_odometry_mm(512);
  std::string last_flow_failure;
  std::optional<TimeNs> last_image_stamp;
  Throttle warn_log(kNsPerSecond);

  dds::Participant participant(config.dds().domain_id(), "tracker_node");
  dds::Writer<topics::Tracks> tracks_writer(participant);
  dds::Writer<topics::HarvestTargets> targets_writer(participant);
  dds::DiagnosticsPublisher diagnostics(participant, "tracker_node", "central");
  dds::ProgressPublisher progress_publisher(participant, "tracker_node");
  NodeProgress progress;
  const std::string checkpoint_path =
      config.checkpoint_file().empty() ? "" : ResolveConfigPath(config_path, config.checkpoint_file());
  LoadedCheckpoint loaded;
  bool restored = false;
  std::vector<HarvestTarget> republish;
  if (!checkpoint_path.empty()) {
    loaded = RestoreTracker(checkpoint_path, config.checkpoint_max_age_s(), WallClockNow(), &tracker);
    if (loaded.checkpoint) {
      restored = true;
      Resume(*loaded.checkpoint, &counters, &progress, &republish);
      loaded.checkpoint.reset();
      inputs.SkipThrough(progress.stamp_ns);
      LogInfo(kComponent, "restored the checkpoint ", checkpoint_path, ": instant ", progress.stamp_ns, " ns, ",
              progress.inputs, " instants, ", counters.targets, " targets; the last step's ", republish.size(),
              " target(s) go out again");
    } else if (!loaded.problem.empty()) {
      LogWarn(kComponent, "checkpoint unusable, starting empty: ", loaded.problem);
    } else {
      LogInfo(kComponent, "no checkpoint ", checkpoint_path, ": starting empty");
    }
  }
  std::optional<CheckpointWriter> checkpoint_writer;
  if (!checkpoint_path.empty()) checkpoint_writer.emplace(checkpoint_path);
  // The consumer keeps the ids it has (deploy/README.md): one it already received is dropped.
  for (const HarvestTarget& t : republish) targets_writer.Write(ToMsg(t));

  // Under `mutex`: runs the step of one instant.
  auto step = [&](const StepInput& input) {
    if (input.ground) ++counters.with_image;
    const TimeNs t0 = MonotonicNow();
    std::vector<HarvestTarget> decided;
    std::optional<TrackArray> track_array;
    try {
      StepResult result = tracker.Step(input);
      ++counters.steps;
      const EgoMotion& m = result.ego_motion;
      flow_used += m.flow_ok;
      odometry_used += m.odometry_used;
      odometry_rejected += m.odometry_rejected;
      predicted += m.predicted;
      if (input.ground) {
        flow_patches.Add(m.flow.patches);
        flow_tracked.Add(m.flow.tracked);
        flow_inliers.Add(m.flow.inliers);
        if (m.flow.ok) {
          flow_sigma_mm.Add(1e3 * std::sqrt(m.flow.motion.covariance_m2.trace()));
          // The flow's motion is since the previous image; the odometry's over the same time.
          if (input.odometry && last_image_stamp) {
            const double dt = ToSeconds(input.stamp - *last_image_stamp);
            flow_vs_odometry_mm.Add(1e3 * (m.flow.motion.translation_m - input.odometry->velocity_m_s * dt).norm());
          }
        } else {
          ++flow_failed;
          last_flow_failure = m.flow.failure;
        }
        last_image_stamp = input.stamp;
      }
      step_ms.Add(ToSeconds(MonotonicNow() - t0) * 1e3);
      for (const HarvestTarget& t : result.targets) {
        ++counters.targets;
        ++counters.decisions[static_cast<int>(t.decision) & 3];
      }
      decided = std::move(result.targets);
      track_array = TrackArray{result.stamp, result.T_field_rig, std::move(result.tracks)};
    } catch (const std::exception& e) {
      ++counters.failed_steps;
      uint64_t held = 0;
      if (warn_log.Allow(MonotonicNow(), &held)) LogWarn(kComponent, "hypotheses dropped: ", e.what());
    }
    progress.stamp_ns = input.stamp;
    ++progress.inputs;
    progress.outputs = counters.targets;
    // Handed over before the targets go out, written just after: a node killed before the write
    // lands restores the checkpoint before and steps this instant again (the writers' history
    // resends it), and its targets go out again with the same ids, which the consumer drops.
    if (checkpoint_writer) checkpoint_writer->Submit(MakeCheckpoint(tracker, counters, progress, decided));
    for (const HarvestTarget& t : decided) {
      targets_writer.Write(ToMsg(t));
      trigger_to_target_ms.Add(ToSeconds(WallClockNow() - t.trigger_stamp_ns) * 1e3);
    }
    if (track_array) tracks_writer.Write(ToMsg(*track_array));
    progress_publisher.Publish(progress);
  };
  auto step_all = [&](std::vector<StepInput> ready) {
    for (const StepInput& input : ready) step(input);
  };

  dds::Reader<topics::GroundImageForTracker> image_reader(participant, [&](const auto& msg, const auto&) {
    const TimeNs stamp = FromMsgTime(msg.header().stamp());
    std::optional<GroundImage> image = FromMsg(msg, region);
    std::lock_guard<std::mutex> lock(mutex);
    if (!image) {
      ++bad_images;
      return;
    }
    std::vector<StepInput> ready;
    inputs.AddImage(stamp, std::move(*image), MonotonicNow(), &ready);
    step_all(std::move(ready));
    sleep.WakeIfSooner(inputs.NextPoll());
  });
  dds::Reader<topics::HypothesesForTracker> hypotheses_reader(participant, [&](const auto& msg, const auto& info) {
    const TimeNs stamp = FromMsgTime(msg.header().stamp());
    std::lock_guard<std::mutex> lock(mutex);
    hypotheses_transfer_ms.Add(ToSeconds(info.reception_timestamp.to_ns() - info.source_timestamp.to_ns()) * 1e3);
    std::vector<StepInput> ready;
    HypothesisArray hypotheses = asparagus::FromMsg(msg);
    inputs.AddHypotheses(stamp, std::move(hypotheses.hypotheses), hypotheses.ground_image_published, MonotonicNow(),
                         &ready);
    step_all(std::move(ready));
    sleep.WakeIfSooner(inputs.NextPoll());
  });
  dds::Reader<topics::OdometryForTracker> odometry_reader(participant, [&](const auto& msg, const auto& info) {
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<StepInput> ready;
    const uint64_t sequence = static_cast<uint64_t>(info.sample_identity.sequence_number().to64long());
    inputs.AddOdometry(FromMsgTime(msg.header().stamp()), FromMsg(msg), sequence, &ready);
    step_all(std::move(ready));
  });
  dds::Reader<topics::Progress> progress_reader(participant, [&](const auto& msg, const auto&) {
    if (msg.node() != config.odometry_node()) return;
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<StepInput> ready;
    inputs.OdometryPublishedThrough(FromMsgTime(msg.header().stamp()), msg.outputs(), &ready);
    step_all(std::move(ready));
  });
  if (config.pacing() == config::LOCKSTEP &&
      !dds::WaitUntilMatched(
          [&] {
            return hypotheses_reader.MatchedWriters() >= 1 && image_reader.MatchedWriters() >= 1 &&
                   (config.odometry_node().empty() || odometry_reader.MatchedWriters() >= 1);
          },
          kComponent, "the writers of hypotheses, ground images and odometry (lockstep)")) {
    return 0;
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    progress_publisher.Publish(progress);
  }

  LogInfo(kComponent, "started: harvest window ", options.rig.harvest_min_m, "-", options.rig.harvest_max_m,
          " m, cutter at x = ", options.rig.cutter_x_m, " m");
  const TimeNs diagnostics_period = FromSeconds(1 / config.diagnostics_rate_hz());
  TimeNs next_diagnostics = MonotonicNow();
  TimeNs last_step_seen = MonotonicNow();
  uint64_t steps_seen = 0, failures_logged = 0;
  std::unique_lock<std::mutex> lock(mutex);
  while (!WaitForShutdown(std::chrono::nanoseconds(0))) {
    // Until the image wait's end, the diagnostics, or the shutdown flag's next look (a signal
    // cannot wake the sleep), whichever comes first.
    TimeNs until = std::min(next_diagnostics, MonotonicNow() + kShutdownCheck);
    if (const std::optional<TimeNs> due = inputs.NextPoll()) until = std::min(until, *due);
    sleep.Until(lock, until);
    const TimeNs now = MonotonicNow();
    std::vector<StepInput> ready;
    inputs.Poll(now, &ready);
    step_all(std::move(ready));
    if (progress.inputs != steps_seen) {
      steps_seen = progress.inputs;
      last_step_seen = now;
    } else if (now - last_step_seen > 5 * kNsPerSecond) {
      // A lockstep run that stalls says why here (the trigger source, only after its timeout).
      last_step_seen = now;
      if (const std::string waiting = inputs.Waiting(); !waiting.empty()) LogInfo(kComponent, "for 5 s: ", waiting);
    }
    if (now < next_diagnostics) continue;
    next_diagnostics = now + diagnostics_period;
    const CheckpointWriter::Stats written = checkpoint_writer ? checkpoint_writer->stats() : CheckpointWriter::Stats{};
    const std::string& checkpoint_problem = written.problem.empty() ? loaded.problem : written.problem;
    if (written.failures > failures_logged) {
      failures_logged = written.failures;
      LogWarn(kComponent, "checkpoint not written (", written.failures, " times): ", written.problem);
    }
    dds::DiagnosticValues v;
    v.Add("steps", counters.steps)
        .Add("steps_with_image", counters.with_image)
        .Add("steps_failed", counters.failed_steps)
        .Add("hypotheses_late", inputs.late_hypotheses())
        .Add("inputs_replayed", inputs.replayed_inputs())
        .Add("inputs_waiting", inputs.Waiting())
        .Add("images_bad", bad_images)
        .Add("images_unused", inputs.unused_images())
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
        .Add("flow_minus_odometry_mm", flow_vs_odometry_mm)
        .Add("hypotheses_transfer_ms", hypotheses_transfer_ms)
        .Add("step_ms", step_ms)
        .Add("trigger_to_target_ms", trigger_to_target_ms)
        .Add("checkpoint_file", checkpoint_path)
        .Add("checkpoint_restored", static_cast<uint64_t>(restored))
        .Add("checkpoint_problem", checkpoint_problem)
        .Add("checkpoint_write_failures", written.failures)
        .Add("checkpoint_writes_replaced", written.replaced)
        .Add("checkpoint_write_ms", written.write_ms)
        .Add("targets_republished", static_cast<uint64_t>(republish.size()));
    const bool warn = counters.failed_steps > 0 || !checkpoint_problem.empty();
    diagnostics.Publish(WallClockNow(), warn ? dds::Health::kWarn : dds::Health::kOk, "tracking", v);
  }
  lock.unlock();
  if (!dds::AwaitAcknowledgments(kNsPerSecond, progress_publisher, targets_writer, tracks_writer)) {
    LogWarn(kComponent, "a reader had not acknowledged every progress, target or track within 1 s of the end");
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::tracker

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "tracker_node", &asparagus::tracker::Run);
}
