// Replay in lockstep (deploy/README.md, "Pacing"): the messages of trigger instant k+1 go out only
// once every process the replay feeds has finished instant k, as the processes report it on
// rt/asparagus/progress, the same protocol the live trigger source waits on (common/lockstep.h
// LockstepGate). Pure: the executable decodes each message's header (MessageFacts), feeds the
// processes' progress in and waits on a condition variable while MayPublish is false.
//
// Which instant a message belongs to is read from its header stamp, every stamp of a perception
// message being its trigger instant (idl/README.md):
//   instant topics   ground_tiles, ground_image, hypotheses, tracks, calib_features, triggers: their
//                    stamp is a trigger instant, and their first message of a stamp starts it;
//   stamped topics   odometry, progress: their stamp places them after the instants before it;
//   other topics     calibration, harvest_targets, diagnostics, unknown ones: in recorded order.
// A message stamped s waits until every process has finished p, the latest instant published
// before s (none: until every process has reported that it is up). An instant message also waits
// until every calibration user holds each replayed calibration that applies to s (as the live
// trigger source's MayFire). The recorded progress of a process waited for is not replayed: that
// process publishes its own.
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
  std::string progress_node;    // rt/asparagus/progress: the process that reported
  // rt/asparagus/calibration: its version and the first instant it applies to.
  std::optional<uint32_t> calibration_version;
  TimeNs calibration_apply_from_ns = 0;
};

enum class InstantRole { kInstant, kStamped, kFree };
InstantRole RoleOf(const std::string& topic);

struct LockstepReplayOptions {
  // The processes fed that finish every instant ("fusion_node", "tracker_node"); non-empty.
  std::vector<std::string> nodes;
  // Those of them that apply calibrations to the tiles they take (fusion_node, camera nodes).
  std::vector<std::string> calibration_users;
  // Need only be up before the first message (a recorder of the outputs).
  std::vector<std::string> ready_nodes;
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
