// Replay in lockstep (deploy/README.md, "Pacing"): the messages of trigger instant k+1 go out only
// once every process the replay feeds has finished instant k, as the processes report it on
// rt/asparagus/progress, the same protocol the live trigger source waits on (common/lockstep.h
// LockstepGate). Pure: the executable decodes each message's header (MessageFacts), feeds the
// processes' progress in and waits on a condition variable while MayPublish is false.
//
// Which instant a message belongs to is read from the recording:
//   - instant topics (ground_tiles, ground_image, hypotheses, tracks, calib_features, triggers)
//     and progress carry a trigger instant in their header stamp (idl/README.md). A message
//     stamped s waits until every process has finished the latest instant published before s; an
//     instant topic's message starts instant s, and also waits until every calibration user holds
//     each replayed calibration that applies to s (as the live trigger source's MayFire);
//   - odometry samples are stamped when they were measured, and reach the vehicle's bus later: in
//     a lockstep run the odometry source publishes, after trigger k is announced, the samples that
//     would have arrived by k, then its progress (stamp k, `outputs` the samples so far). So sample
//     n of the source's writer (its sequence number) belongs to the first instant whose recorded
//     progress counts n samples, and waits as a message stamped with that instant does;
//   - the rest (calibration, harvest_targets, diagnostics, unknown topics) goes in recorded order.
// The recording's order alone cannot tell: the recorder receives each writer's messages on its
// own, so a tile can be logged after the hypotheses fused from it. Nothing goes before every
// process is up, and the recorded progress of the processes waited for is not replayed.
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/lockstep.h"
#include "common/time.h"

namespace asparagus::recording {

// What the executable reads of a message's bytes (its type's header).
struct MessageFacts {
  std::optional<TimeNs> stamp;  // header stamp; nullopt for a topic outside the catalogue
  uint64_t sequence = 0;        // the writer's sequence number (MCAP message sequence), from 1
  std::string progress_node;    // rt/asparagus/progress: the process that reported
  // rt/asparagus/calibration: its version and the first instant it applies to.
  std::optional<uint32_t> calibration_version;
  TimeNs calibration_apply_from_ns = 0;
};

// Whether the topic's header stamp is the trigger instant of the message (see above).
bool IsInstantTopic(const std::string& topic);

// The odometry source's recorded progress: by trigger `stamp_ns`, `samples` published in all.
struct OdometryBatch {
  TimeNs stamp_ns = 0;
  uint64_t samples = 0;
};

struct LockstepReplayOptions {
  // The processes fed that finish every instant ("fusion_node", "tracker_node"); non-empty.
  std::vector<std::string> nodes;
  // Those of them that apply calibrations to the tiles they take (fusion_node, camera nodes).
  std::vector<std::string> calibration_users;
  // Need only be up before the first message (a recorder of the outputs).
  std::vector<std::string> ready_nodes;
  // The odometry topic's samples are placed by the progress of this process ("sim_odometry"),
  // `batches` read from the whole recording first, in order; empty: in recorded order.
  std::string odometry_node;
  std::vector<OdometryBatch> batches;
};

class LockstepReplay {
 public:
  // Throws std::invalid_argument for no nodes, or a calibration user that is not a node.
  explicit LockstepReplay(LockstepReplayOptions options);

  // A process's progress, as it arrives.
  void OnProgress(const std::string& node, const NodeProgress& progress);

  // The next message, in replay order: false when it is not to be published (the recorded
  // progress of a process waited for). Once admitted, it may go when MayPublish holds, then Published.
  bool Admit(const std::string& topic, const MessageFacts& facts);
  bool MayPublish() const;
  void Published();
  // Every process has finished the last instant published (the replay may end).
  bool Done() const;
  // What the admitted message (or Done) still waits for, for a stall's message.
  std::string Waiting() const;

  // The latest instant published; nullopt before the first.
  std::optional<TimeNs> last_instant() const;

 private:
  std::optional<TimeNs> LatestBefore(TimeNs stamp) const;
  std::optional<TimeNs> BatchOf(uint64_t sample) const;

  LockstepReplayOptions options_;
  LockstepGate gate_;
  std::set<TimeNs> instants_;  // published
  // The admitted message: the instant that must be finished first, the instant it starts, its
  // calibration.
  std::optional<TimeNs> after_;
  std::optional<TimeNs> starts_;
  std::optional<TimeNs> fires_;
  std::optional<std::pair<uint32_t, TimeNs>> calibration_;
};

}  // namespace asparagus::recording
