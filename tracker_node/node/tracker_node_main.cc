// tracker_node CONFIG: Kalman-tracks the hypotheses of each instant (rt/asparagus/hypotheses) with
// ego-motion from the fused ground image (rt/asparagus/ground_image) and the vehicle's odometry
// (rt/asparagus/odometry) when it is published; publishes the tracks (rt/asparagus/tracks) and
// each decision once (rt/asparagus/harvest_targets).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>

#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/diagnostics.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/stats.h"
#include "common/topics.h"
#include "tracker_node/step_inputs.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {
namespace {

constexpr const char* kComponent = "tracker_node";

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

int Run(const std::string& config_path) {
  const auto config = LoadConfig<config::TrackerNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  const TrackerOptions options = ToTrackerOptions(config, rig);
  if (const std::string problems = options.Problems(); !problems.empty()) {
    throw ConfigError(config_path + ": " + problems + "\n");
  }
  dds::LoadProfiles(config.dds(), config_path);
  const GroundGrid region = ToGroundGrid(rig.ground_region());

  std::mutex mutex;  // everything below
  Tracker tracker(options);
  StepInputOptions input_options;
  input_options.pacing = config.pacing();
  input_options.image_wait_ns = FromSeconds(config.image_wait_s());
  input_options.odometry_max_age_ns = FromSeconds(config.odometry_max_age_s());
  input_options.wait_for_odometry = !config.odometry_node().empty();
  input_options.max_pending = static_cast<int>(config.max_pending_instants());
  StepInputs inputs(input_options);
  uint64_t steps = 0, targets = 0, bad_images = 0, failed_steps = 0, with_image = 0;
  uint64_t decisions[4] = {0, 0, 0, 0};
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

  // Under `mutex`: runs the step of one instant.
  auto step = [&](const StepInput& input) {
    if (input.ground) ++with_image;
    const TimeNs t0 = MonotonicNow();
    try {
      const StepResult result = tracker.Step(input);
      ++steps;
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
        targets_writer.Write(ToMsg(t));
        ++targets;
        ++decisions[static_cast<int>(t.decision) & 3];
        trigger_to_target_ms.Add(ToSeconds(WallClockNow() - t.trigger_stamp_ns) * 1e3);
      }
      tracks_writer.Write(ToMsg(TrackArray{result.stamp, result.T_field_rig, result.tracks}));
    } catch (const std::exception& e) {
      ++failed_steps;
      uint64_t held = 0;
      if (warn_log.Allow(MonotonicNow(), &held)) LogWarn(kComponent, "hypotheses dropped: ", e.what());
    }
    progress.stamp_ns = input.stamp;
    ++progress.inputs;
    progress.outputs = targets;
    progress_publisher.Publish(progress);
  };
  auto step_all = [&](std::vector<StepInput> ready) {
    for (const StepInput& input : ready) step(input);
  };

  dds::Reader<topics::GroundImage> image_reader(participant, [&](const auto& msg, const auto&) {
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
  });
  dds::Reader<topics::Hypotheses> hypotheses_reader(participant, [&](const auto& msg, const auto& info) {
    const TimeNs stamp = FromMsgTime(msg.header().stamp());
    std::lock_guard<std::mutex> lock(mutex);
    hypotheses_transfer_ms.Add(ToSeconds(info.reception_timestamp.to_ns() - info.source_timestamp.to_ns()) * 1e3);
    std::vector<StepInput> ready;
    HypothesisArray hypotheses = asparagus::FromMsg(msg);
    inputs.AddHypotheses(stamp, std::move(hypotheses.hypotheses), hypotheses.ground_image_published, MonotonicNow(),
                         &ready);
    step_all(std::move(ready));
  });
  dds::Reader<topics::Odometry> odometry_reader(participant, [&](const auto& msg, const auto&) {
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<StepInput> ready;
    inputs.AddOdometry(FromMsgTime(msg.header().stamp()), FromMsg(msg), &ready);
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

  LogInfo(kComponent, "started: harvest window ", options.harvest_min_m, "-", options.harvest_max_m,
          " m, cutter at x = ", options.cutter_x_m, " m");
  const TimeNs diagnostics_period = FromSeconds(1 / config.diagnostics_rate_hz());
  TimeNs next_diagnostics = MonotonicNow();
  while (!WaitForShutdown(std::chrono::milliseconds(1))) {
    std::lock_guard<std::mutex> lock(mutex);
    const TimeNs now = MonotonicNow();
    std::vector<StepInput> ready;
    inputs.Poll(now, &ready);
    step_all(std::move(ready));
    if (now < next_diagnostics) continue;
    next_diagnostics = now + diagnostics_period;
    dds::DiagnosticValues v;
    v.Add("steps", steps)
        .Add("steps_with_image", with_image)
        .Add("steps_failed", failed_steps)
        .Add("hypotheses_late", inputs.late_hypotheses())
        .Add("images_bad", bad_images)
        .Add("images_unused", inputs.unused_images())
        .Add("targets", targets)
        .Add("targets_harvest", decisions[1])
        .Add("targets_discard", decisions[2])
        .Add("targets_leave", decisions[3])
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
        .Add("trigger_to_target_ms", trigger_to_target_ms);
    diagnostics.Publish(WallClockNow(), failed_steps > 0 ? dds::Health::kWarn : dds::Health::kOk, "tracking", v);
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::tracker

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "tracker_node", &asparagus::tracker::Run);
}
