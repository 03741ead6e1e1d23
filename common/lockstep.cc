#include "common/lockstep.h"

#include <algorithm>
#include <stdexcept>

namespace asparagus {

LockstepGate::LockstepGate(LockstepOptions options) : options_(std::move(options)) {
  if (options_.instant_nodes.empty()) throw std::invalid_argument("LockstepOptions: no instant nodes");
  if (options_.feature_receiver.empty() != options_.feature_senders.empty()) {
    throw std::invalid_argument("LockstepOptions: feature senders and a receiver go together");
  }
}

void LockstepGate::OnProgress(const std::string& node, const NodeProgress& progress) {
  const auto known = progress_.find(node);
  const bool sender = std::find(options_.feature_senders.begin(), options_.feature_senders.end(), node) !=
                      options_.feature_senders.end();
  if (sender && known != progress_.end() && progress.outputs < known->second.outputs) {
    earlier_outputs_[node] += known->second.outputs;
  }
  progress_[node] = progress;
}

void LockstepGate::OnCalibration(uint32_t version, TimeNs apply_from_ns) { calibrations_[version] = apply_from_ns; }

const NodeProgress* LockstepGate::Find(const std::string& node) const {
  const auto it = progress_.find(node);
  return it == progress_.end() ? nullptr : &it->second;
}

std::vector<std::string> LockstepGate::Unready() const {
  std::vector<std::string> waiting;
  auto check = [&](const std::string& node) {
    const std::string clause = node + " to start";
    if (!node.empty() && Find(node) == nullptr && std::find(waiting.begin(), waiting.end(), clause) == waiting.end()) {
      waiting.push_back(clause);
    }
  };
  for (const auto& n : options_.instant_nodes) check(n);
  for (const auto& n : options_.calibration_users) check(n);
  for (const auto& n : options_.feature_senders) check(n);
  for (const auto& n : options_.ready_nodes) check(n);
  check(options_.feature_receiver);
  check(options_.calibrator);
  check(options_.odometry_node);
  return waiting;
}

std::vector<std::string> LockstepGate::Unfinished(TimeNs stamp_ns) const {
  std::vector<std::string> waiting = Unready();
  for (const auto& n : options_.instant_nodes) {
    const NodeProgress* p = Find(n);
    if (p != nullptr && p->stamp_ns < stamp_ns) waiting.push_back(n + " to finish " + std::to_string(stamp_ns));
  }
  if (!options_.feature_receiver.empty()) {
    uint64_t sent = 0;
    for (const auto& n : options_.feature_senders) {
      if (const NodeProgress* p = Find(n)) sent += p->outputs;
      if (const auto e = earlier_outputs_.find(n); e != earlier_outputs_.end()) sent += e->second;
    }
    const NodeProgress* r = Find(options_.feature_receiver);
    if (r != nullptr && r->inputs < sent) {
      waiting.push_back(options_.feature_receiver + " to consume " + std::to_string(sent - r->inputs) +
                        " more feature messages");
    }
  }
  if (!options_.calibrator.empty()) {
    const NodeProgress* c = Find(options_.calibrator);
    const uint32_t seen = calibrations_.empty() ? 0 : calibrations_.rbegin()->first;
    if (c != nullptr && c->calibration_version > seen) {
      waiting.push_back("calibration version " + std::to_string(c->calibration_version) + " of " +
                        options_.calibrator + " to arrive");
    }
  }
  return waiting;
}

std::vector<std::string> LockstepGate::Unfired(TimeNs stamp_ns) const {
  std::vector<std::string> waiting = Unready();
  if (!options_.odometry_node.empty()) {
    const NodeProgress* p = Find(options_.odometry_node);
    if (p != nullptr && p->stamp_ns < stamp_ns) {
      waiting.push_back(options_.odometry_node + " to publish up to " + std::to_string(stamp_ns));
    }
  }
  uint32_t needed = 0;
  for (const auto& [version, apply_from] : calibrations_) {
    if (apply_from <= stamp_ns) needed = std::max(needed, version);
  }
  for (const auto& n : options_.calibration_users) {
    const NodeProgress* p = Find(n);
    if (p != nullptr && p->calibration_version < needed) {
      waiting.push_back(n + " to take calibration version " + std::to_string(needed));
    }
  }
  return waiting;
}

bool LockstepGate::Ready() const { return Unready().empty(); }
bool LockstepGate::Finished(TimeNs stamp_ns) const { return Unfinished(stamp_ns).empty(); }
bool LockstepGate::MayFire(TimeNs stamp_ns) const { return Unfired(stamp_ns).empty(); }

namespace {

std::string Join(const std::vector<std::string>& clauses) {
  std::string text;
  for (const std::string& w : clauses) text += (text.empty() ? "" : "; ") + w;
  return text;
}

}  // namespace

std::string LockstepGate::WaitingToFinish(TimeNs stamp_ns) const { return Join(Unfinished(stamp_ns)); }
std::string LockstepGate::WaitingToFire(TimeNs stamp_ns) const { return Join(Unfired(stamp_ns)); }

std::string LockstepGate::Waiting(TimeNs stamp_ns) const {
  std::vector<std::string> all = Unfinished(stamp_ns);
  for (std::string& w : Unfired(stamp_ns)) {
    bool seen = false;
    for (const std::string& a : all) seen = seen || a == w;
    if (!seen) all.push_back(std::move(w));
  }
  return Join(all);
}

void CalibrationFollower::OnCalibratorProgress(uint32_t published_version) {
  heard_ = true;
  published_ = std::max(published_, published_version);
}

void CalibrationFollower::OnHeld(uint32_t version) { held_ = std::max(held_, version); }

std::string CalibrationFollower::Waiting() const {
  if (!heard_) return calibrator_ + "'s progress (the calibration it published)";
  if (held_ < published_) return "calibration version " + std::to_string(published_) + " from " + calibrator_;
  return "";
}

}  // namespace asparagus
