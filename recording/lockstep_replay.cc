#include "recording/lockstep_replay.h"

#include <algorithm>
#include <stdexcept>

namespace asparagus::recording {
namespace {

constexpr const char* kOdometryTopic = "rt/asparagus/odometry";
constexpr const char* kProgressTopic = "rt/asparagus/progress";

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
  for (size_t i = 1; i < o.batches.size(); ++i) {
    if (o.batches[i].samples < o.batches[i - 1].samples || o.batches[i].stamp_ns < o.batches[i - 1].stamp_ns) {
      throw std::invalid_argument("lockstep replay: the progress of " + o.odometry_node + " goes back at " +
                                  std::to_string(o.batches[i].stamp_ns));
    }
  }
  return g;
}

}  // namespace

bool IsInstantTopic(const std::string& topic) {
  static const std::set<std::string> instant = {"rt/asparagus/ground_tiles", "rt/asparagus/ground_image",
                                                "rt/asparagus/hypotheses",   "rt/asparagus/tracks",
                                                "rt/asparagus/calib_features", "rt/asparagus/triggers"};
  return instant.count(topic) > 0;
}

LockstepReplay::LockstepReplay(LockstepReplayOptions options)
    : options_(std::move(options)), gate_(GateOptions(options_)) {}

void LockstepReplay::OnProgress(const std::string& node, const NodeProgress& progress) {
  gate_.OnProgress(node, progress);
}

std::optional<TimeNs> LockstepReplay::BatchOf(uint64_t sample) const {
  const auto& b = options_.batches;
  const auto it = std::lower_bound(b.begin(), b.end(), sample,
                                   [](const OdometryBatch& batch, uint64_t n) { return batch.samples < n; });
  if (it == b.end()) return std::nullopt;
  return it->stamp_ns;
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
  if (topic == kOdometryTopic) {
    if (options_.odometry_node.empty()) return true;
    // A sample after the last recorded batch goes after the last instant.
    const std::optional<TimeNs> batch = BatchOf(facts.sequence);
    after_ = batch ? LatestBefore(*batch) : last_instant();
    return true;
  }
  if (!facts.stamp) return true;
  if (topic == kProgressTopic) {
    after_ = LatestBefore(*facts.stamp);
  } else if (IsInstantTopic(topic)) {
    after_ = LatestBefore(*facts.stamp);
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
