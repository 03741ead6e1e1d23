// Groups the cameras' ground tiles by trigger instant (issue 5, "Synchronisation"): checks each
// tile, then joins them with the common StampJoiner. A pure state machine: the caller passes its
// clock in, so replays give the same instants.
#pragma once

#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/stamp_joiner.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::config {
class Rig;
}  // namespace asparagus::config

namespace asparagus::fusion {

struct SyncOptions {
  // From the rig (ToSyncOptions): its cameras, in the order instants list their tiles (non-empty,
  // unique), and the tiles' grid (its ground region grown by its tile margin: ToTileGrid), on
  // whose lattice and inside which every tile must lie.
  std::vector<std::string> camera_ids;
  GroundGrid region;
  // The fusion_node config's fields `pacing`, `sync_wait_s`, `adaptive_wait` and
  // `max_pending_instants` (fusion_node_config.proto: each with its unit, rule and default; the
  // others are not read). LOCKSTEP: every tile of an instant is waited for (every camera, or the
  // ones the trigger source announced). adaptive_wait's min_s must not exceed sync_wait_s, its bound.
  config::FusionNodeConfig config;
};

// The options of a fusion_node config and its rig.
SyncOptions ToSyncOptions(const config::FusionNodeConfig& config, const config::Rig& rig);

class TileSynchroniser {
 public:
  // Throws std::invalid_argument naming the problem for unusable options (a config field that
  // breaks its rule: CheckConfigRules).
  explicit TileSynchroniser(SyncOptions options);

  // Offers a tile received at `now_ns` (the caller's clock; any monotonic clock). Returns the
  // instants that become ready, oldest first: its own when it completes the instant, and older
  // incomplete ones that can no longer complete. A bad tile is dropped and counted, never thrown.
  std::vector<Instant> Add(GroundTile tile, TimeNs now_ns);
  // Returns, oldest first, the instants whose wait has run out by `now_ns` (degraded), and those
  // older than them.
  std::vector<Instant> Poll(TimeNs now_ns);
  // REALTIME: when Poll next has an instant to give (the earliest wait's end, at the wait as it
  // is now), so that the caller sleeps until then; none in LOCKSTEP or while no instant waits. An
  // Add may bring it forward.
  std::optional<TimeNs> NextPoll() const { return joiner_.NextDeadline(); }
  // The trigger source's announcement of instant `stamp_ns`: the cameras that deliver a tile of
  // it; the others are not waited for. Unknown camera ids are ignored.
  std::vector<Instant> Expect(TimeNs stamp_ns, const std::vector<std::string>& camera_ids);

  // Calibration versions accepted for a camera besides 0 (the nominal calibration); the node
  // adds each version calib_node publishes. Unknown cameras are ignored.
  void AcceptCalibrationVersion(const std::string& camera_id, uint32_t version);
  // Tiles and announcements of instants at or before `stamp_ns` are dropped (counted in
  // SyncCounters::replayed): a node restarted after publishing that instant receives them again
  // from the camera writers' and the trigger source's history.
  void SkipThrough(TimeNs stamp_ns) { skip_through_ns_ = stamp_ns; }

  const SyncCounters& counters() const { return counters_; }
  // The reason the last tile was dropped (empty if none was), for throttled logging.
  const std::string& last_problem() const { return last_problem_; }
  size_t pending() const { return joiner_.pending(); }
  // REALTIME: how long an instant now waits for its tiles after the first, ns.
  TimeNs wait_ns() const { return joiner_.wait_ns(); }

 private:
  bool Check(const GroundTile& tile, int* camera);
  // A tile of instant `stamp_ns` came at `now_ns` (`added`: the joiner's answer): its delay after
  // the instant's first tile joins the window, and the wait follows.
  void Adapt(TimeNs stamp_ns, TimeNs now_ns, JoinAdded added);
  std::vector<Instant> ToInstants(StampJoiner<GroundTile>::Ready joined);
  void Drop(uint64_t& counter, std::string reason);

  SyncOptions options_;
  StampJoiner<GroundTile> joiner_;
  std::vector<std::set<uint32_t>> calibration_versions_;
  TimeNs adapt_min_ns_ = 0, adapt_margin_ns_ = 0;  // adaptive_wait's, in ns
  std::map<TimeNs, TimeNs> first_tile_ns_;  // of the recent instants, by stamp
  std::deque<TimeNs> delays_ns_;            // the window, oldest first
  SyncCounters counters_;
  std::string last_problem_;
  std::optional<TimeNs> skip_through_ns_;
};

}  // namespace asparagus::fusion
