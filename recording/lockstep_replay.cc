#include "recording/lockstep_replay.h"

#include <algorithm>
#include <stdexcept>

namespace asparagus::recording {
namespace {

LockstepOptions GateOptions(const LockstepReplayOptions& o) {
  if (o.nodes.empty()) throw std::invalid_argument("lockstep replay: no process to wait for");
  for (const std::string& user : o.calibration_users) {
    if (std::find(o.nodes.begin(), o.nodes.end(), user) == o.nodes.end()) {
      throw std::invalid_argument("lockstep replay: calibration user " + user + " is not a process waited for");
    }
  }
  LockstepOptions g;
  g.instant_nodes = o.nodes;
  g.calibration_users = o.calibration_users;
  g.ready_nodes = o.ready_nodes;
  return g;
}

}  // namespace

InstantRole RoleOf(const std::string& topic) {
  static const std::set<std::string> instant = {"rt/asparagus/ground_tiles", "rt/asparagus/ground_image",
                                                "rt/asparagus/hypotheses",   "rt/asparagus/tracks",
                                                "rt/asparagus/calib_features", "rt/asparagus/triggers"};
  static const std::set<std::string> stamped = {"rt/asparagus/odometry", "rt/asparagus/progress"};
  if (instant.count(topic)) return InstantRole::kInstant;
  if (stamped.count(topic)) return InstantRole::kStamped;
  return InstantRole::kFree;
}

LockstepReplay::LockstepReplay(LockstepReplayOptions options)
    : options_(std::move(options)), gate_(GateOptions(options_)) {}

void LockstepReplay::OnProgress(const std::string& node, const NodeProgress& progress) {
  gate_.OnProgress(node, progress);
}

std::optional<TimeNs> LockstepReplay::LatestBefore(TimeNs stamp) const {
  const auto it = instants_.lower_bound(stamp);
  if (it == instants_.begin()) return std::nullopt;
  return *std::prev(it);
}

bool LockstepReplay::Admit(const std::string& topic, const MessageFacts& facts) {
  after_ = starts_ = fires_ = std::nullopt;
  calibration_ = std::nullopt;
  auto among = [&](const std::vector<std::string>& nodes) {
    return std::find(nodes.begin(), nodes.end(), facts.progress_node) != nodes.end();
  };
  if (!facts.progress_node.empty() && (among(options_.nodes) || among(options_.ready_nodes))) return false;
  if (facts.calibration_version) calibration_ = std::make_pair(*facts.calibration_version, facts.calibration_apply_from_ns);
  const InstantRole role = RoleOf(topic);
  if (role == InstantRole::kFree || !facts.stamp) return true;
  after_ = LatestBefore(*facts.stamp);
  if (role == InstantRole::kInstant) {
    fires_ = *facts.stamp;
    if (!instants_.count(*facts.stamp)) starts_ = *facts.stamp;
  }
  return true;
}

bool LockstepReplay::MayPublish() const {
  if (!gate_.Ready()) return false;
  if (after_ && !gate_.Finished(*after_)) return false;
  return !fires_ || gate_.MayFire(*fires_);
}

void LockstepReplay::Published() {
  if (starts_) instants_.insert(*starts_);
  if (calibration_) gate_.OnCalibration(calibration_->first, calibration_->second);
  after_ = starts_ = fires_ = std::nullopt;
  calibration_ = std::nullopt;
}

bool LockstepReplay::Done() const { return gate_.Ready() && (instants_.empty() || gate_.Finished(*instants_.rbegin())); }

std::string LockstepReplay::Waiting() const {
  if (!gate_.Ready()) return gate_.WaitingToFinish(0);
  if (after_ && !gate_.Finished(*after_)) return gate_.WaitingToFinish(*after_);
  if (fires_) return gate_.WaitingToFire(*fires_);
  return instants_.empty() ? "" : gate_.WaitingToFinish(*instants_.rbegin());
}

std::optional<TimeNs> LockstepReplay::last_instant() const {
  if (instants_.empty()) return std::nullopt;
  return *instants_.rbegin();
}

}  // namespace asparagus::recording
