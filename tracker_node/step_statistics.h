// What tracker_node reports of its steps (its diagnostics): the counters its checkpoint keeps, the
// ego-motion's health, and recent percentiles of the step's figures. Pure: durations and stamps
// are arguments, so that a test gives them by hand.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/harvest_target.h"
#include "common/stats.h"
#include "common/time.h"
#include "tracker_node/tracker.h"

namespace asparagus::tracker {

namespace proto {
class NodeCheckpoint;
}  // namespace proto

// The counters a checkpoint keeps, so that a restarted node counts on.
struct StepCounters {
  uint64_t steps = 0;         // instants stepped
  uint64_t failed_steps = 0;  // instants whose step threw (their hypotheses are dropped)
  uint64_t with_image = 0;    // instants handled with their fused ground image (stepped or failed)
  uint64_t targets = 0;       // targets decided
  uint64_t decisions[4] = {0, 0, 0, 0};  // targets per Decision value (kNone, kHarvest, kDiscard, kLeave)
};

// The ego-motion's health since the start (not kept in the checkpoint): which source moved the
// tracks, and how often the flow failed on an image.
struct MotionCounters {
  uint64_t flow_used = 0, odometry_used = 0, odometry_rejected = 0, predicted = 0;  // EgoMotion's flags
  uint64_t flow_failed = 0;       // steps with an image whose flow was not ok
  std::string last_flow_failure;  // FlowResult::failure of the last of them
};

// Recent windows of the step's figures.
struct StepFigures {
  // A hypotheses sample's DDS transfer (source stamp to reception), the Step call, and a target's
  // trigger instant to its publication; milliseconds.
  RecentPercentiles hypotheses_transfer_ms{2048}, step_ms{2048}, trigger_to_target_ms{1024};
  // Per step with an image: the flow's patches, those tracked, its inliers (counts).
  RecentPercentiles flow_patches{512}, flow_tracked{512}, flow_inliers{512};
  // Per step whose flow was ok: sqrt(trace) of its covariance, and the distance between its
  // translation and the odometry's velocity times the time since the previous image (when the
  // step had odometry and an earlier step had an image); millimetres.
  RecentPercentiles flow_sigma_mm{512}, flow_minus_odometry_mm{512};
};

class StepStatistics {
 public:
  // A step of `input` that gave `result`; `step_ns` is how long the Step call took.
  void Record(const StepInput& input, const StepResult& result, TimeNs step_ns);
  // A step of `input` that threw.
  void RecordFailure(const StepInput& input);
  // A hypotheses sample sent at `source_ns` and received at `reception_ns` (one clock: the wall's).
  void RecordTransfer(TimeNs source_ns, TimeNs reception_ns);
  // `target` published at `wall_now_ns`.
  void RecordTargetOut(const HarvestTarget& target, TimeNs wall_now_ns);
  // A ground image that did not fit the ground region (dropped before the join).
  void RecordBadImage() { ++bad_images_; }

  // The counters into `checkpoint` (its steps, targets, decisions, steps_with_image, steps_failed),
  // and back from a restored one (the rest starts afresh).
  void Save(proto::NodeCheckpoint* checkpoint) const;
  void Restore(const proto::NodeCheckpoint& checkpoint);

  const StepCounters& counters() const { return counters_; }
  const MotionCounters& motion() const { return motion_; }
  const StepFigures& figures() const { return figures_; }
  uint64_t bad_images() const { return bad_images_; }

 private:
  // The flow's figures of a step with an image.
  void RecordFlow(const StepInput& input, const FlowResult& flow);

  StepCounters counters_;
  MotionCounters motion_;
  StepFigures figures_;
  uint64_t bad_images_ = 0;
  std::optional<TimeNs> last_image_stamp_;  // of the last step with an image that did not throw
};

}  // namespace asparagus::tracker
