#include "tracker_node/step_statistics.h"

#include <cmath>

#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {

void StepStatistics::Record(const StepInput& input, const StepResult& result, TimeNs step_ns) {
  if (input.ground) ++counters_.with_image;
  ++counters_.steps;
  const EgoMotion& m = result.ego_motion;
  motion_.flow_used += m.flow_ok;
  motion_.odometry_used += m.odometry_used;
  motion_.odometry_rejected += m.odometry_rejected;
  motion_.predicted += m.predicted;
  if (input.ground) RecordFlow(input, m.flow);
  figures_.step_ms.Add(ToSeconds(step_ns) * 1e3);
  for (const HarvestTarget& t : result.targets) {
    ++counters_.targets;
    ++counters_.decisions[static_cast<int>(t.decision) & 3];
  }
}

void StepStatistics::RecordFlow(const StepInput& input, const FlowResult& flow) {
  figures_.flow_patches.Add(flow.patches);
  figures_.flow_tracked.Add(flow.tracked);
  figures_.flow_inliers.Add(flow.inliers);
  if (flow.ok) {
    figures_.flow_sigma_mm.Add(1e3 * std::sqrt(flow.motion.covariance_m2.trace()));
    // The flow's motion is since the previous image; the odometry's over the same time.
    if (input.odometry && last_image_stamp_) {
      const double dt = ToSeconds(input.stamp - *last_image_stamp_);
      figures_.flow_minus_odometry_mm.Add(1e3 * (flow.motion.translation_m - input.odometry->velocity_rig_m_s * dt).norm());
    }
  } else {
    ++motion_.flow_failed;
    motion_.last_flow_failure = flow.failure;
  }
  last_image_stamp_ = input.stamp;
}

void StepStatistics::RecordFailure(const StepInput& input) {
  if (input.ground) ++counters_.with_image;
  ++counters_.failed_steps;
}

void StepStatistics::RecordTransfer(TimeNs source_ns, TimeNs reception_ns) {
  figures_.hypotheses_transfer_ms.Add(ToSeconds(reception_ns - source_ns) * 1e3);
}

void StepStatistics::RecordTargetOut(const HarvestTarget& target, TimeNs wall_now_ns) {
  figures_.trigger_to_target_ms.Add(ToSeconds(wall_now_ns - target.trigger_stamp_ns) * 1e3);
}

void StepStatistics::Save(proto::NodeCheckpoint* checkpoint) const {
  checkpoint->set_steps(counters_.steps);
  checkpoint->set_targets(counters_.targets);
  checkpoint->clear_decisions();
  for (uint64_t d : counters_.decisions) checkpoint->add_decisions(d);
  checkpoint->set_steps_with_image(counters_.with_image);
  checkpoint->set_steps_failed(counters_.failed_steps);
}

void StepStatistics::Restore(const proto::NodeCheckpoint& checkpoint) {
  *this = StepStatistics();
  counters_.steps = checkpoint.steps();
  counters_.targets = checkpoint.targets();
  for (int i = 0; i < 4 && i < checkpoint.decisions_size(); ++i) counters_.decisions[i] = checkpoint.decisions(i);
  counters_.with_image = checkpoint.steps_with_image();
  counters_.failed_steps = checkpoint.steps_failed();
}

}  // namespace asparagus::tracker
