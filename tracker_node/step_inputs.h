// Joins what one tracker step needs: an instant's hypotheses, its fused ground image when fusion
// sent one, and the odometry at its stamp (pure: the caller's clock is an argument). The instants
// come out as StepInputs in stamp order.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "common/stamp_joiner.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {

class StepInputs {
 public:
  // The options are the tracker_node config's fields `pacing`, `image_wait_s`,
  // `odometry_max_age_s`, `odometry_node` and `max_pending_instants` (tracker_node_config.proto: each
  // with its unit, rule and default; the others are not read). LOCKSTEP with an `odometry_node`: an
  // instant waits until that source reports it has published everything up to the instant's
  // stamp, and every sample it published by then has arrived (OdometryPublishedThrough). Throws
  // std::invalid_argument naming a field that breaks its rule (CheckConfigRules).
  explicit StepInputs(const config::TrackerNodeConfig& config);

  // Each appends the instants that become ready to step to *ready, oldest first.
  void AddHypotheses(TimeNs stamp, std::vector<Hypothesis> hypotheses, bool image_published, TimeNs now,
                     std::vector<StepInput>* ready);
  // The image's instant is its trigger_stamp_ns.
  void AddImage(GroundImage image, TimeNs now, std::vector<StepInput>* ready);
  // The sample's instant is its stamp_ns. `sequence`: the sample's number in its writer's stream
  // (1, 2, ...: DDS's sequence number), so that a tracker restarted mid-run, which never saw the
  // first samples, still knows when every sample the source reports published has arrived.
  void AddOdometry(const Odometry& odometry, uint64_t sequence, std::vector<StepInput>* ready);
  // The odometry source's progress: everything up to `stamp` published, `samples` in all.
  void OdometryPublishedThrough(TimeNs stamp, uint64_t samples, std::vector<StepInput>* ready);
  // REALTIME: the instants whose image wait ran out.
  void Poll(TimeNs now, std::vector<StepInput>* ready);
  // REALTIME: when Poll next has an instant to release (the earliest image wait's end), so that
  // the caller sleeps until then; none in LOCKSTEP or while no instant waits. An Add may bring it
  // forward.
  std::optional<TimeNs> NextPoll() const { return joiner_.NextDeadline(); }
  // Hypotheses and images at or before `stamp` are dropped (counted in replayed_inputs): a tracker
  // restored from a checkpoint of that instant receives them again from the writers' history.
  void SkipThrough(TimeNs stamp) { skip_through_ = stamp; }

  // Hypotheses of an instant already stepped (or a duplicate): dropped.
  uint64_t late_hypotheses() const { return late_hypotheses_; }
  // Images that no hypotheses came for (or came after their instant was stepped).
  uint64_t unused_images() const { return unused_images_; }
  // What the oldest instant still waits for (empty when none waits): for a stalled run's diagnostics.
  std::string Waiting() const;
  // Hypotheses and images dropped by SkipThrough.
  uint64_t replayed_inputs() const { return replayed_inputs_; }

 private:
  struct Part {
    std::vector<Hypothesis> hypotheses;
    std::optional<GroundImage> image;
  };
  // An input at or before the restored checkpoint's instant (SkipThrough): counted, not joined.
  bool Replayed(TimeNs stamp);
  void Collect(StampJoiner<Part>::Ready joined, std::vector<StepInput>* ready);
  void Release(std::vector<StepInput>* ready);
  std::optional<Odometry> OdometryAt(TimeNs stamp) const;

  config::TrackerNodeConfig config_;
  StampJoiner<Part> joiner_;
  std::deque<StepInput> held_;  // joined, waiting for the odometry (LOCKSTEP)
  std::deque<Odometry> odometry_;  // by stamp, the last few
  std::optional<TimeNs> odometry_through_;
  uint64_t odometry_published_ = 0, odometry_received_ = 0;  // the latter: the highest sequence
  uint64_t late_hypotheses_ = 0, unused_images_ = 0, replayed_inputs_ = 0;
  std::optional<TimeNs> skip_through_;
};

}  // namespace asparagus::tracker
