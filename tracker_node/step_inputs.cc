#include "tracker_node/step_inputs.h"

#include <algorithm>
#include <stdexcept>

#include "common/config.h"

namespace asparagus::tracker {
namespace {

constexpr int kHypotheses = 0, kImage = 1;
// Odometry samples kept: a second's worth at the 50 Hz of a wheel encoder.
constexpr size_t kOdometryKept = 64;

// The fields of TrackerNodeConfig that StepInputs reads.
const std::vector<std::string> kFields = {"pacing", "image_wait_s", "odometry_max_age_s", "odometry_node",
                                          "max_pending_instants"};

JoinOptions ToJoinOptions(const config::TrackerNodeConfig& c) {
  CheckConfigRules(c, "StepInputs", kFields);
  JoinOptions j;
  j.sources = {"hypotheses", "ground_image"};
  j.pacing = c.pacing();
  j.wait_ns = FromSeconds(c.image_wait_s());
  j.max_pending = static_cast<int>(c.max_pending_instants());
  return j;
}

}  // namespace

StepInputs::StepInputs(const config::TrackerNodeConfig& config) : config_(config), joiner_(ToJoinOptions(config)) {}

void StepInputs::AddHypotheses(TimeNs stamp, std::vector<Hypothesis> hypotheses, bool image_published, TimeNs now,
                               std::vector<StepInput>* ready) {
  if (Replayed(stamp)) return;
  StampJoiner<Part>::Ready joined;
  Part part;
  part.hypotheses = std::move(hypotheses);
  if (joiner_.Add(kHypotheses, stamp, std::move(part), now, &joined) != JoinAdded::kAccepted) ++late_hypotheses_;
  else joiner_.Expect(stamp, {true, image_published}, &joined);
  Collect(std::move(joined), ready);
}

void StepInputs::AddImage(GroundImage image, TimeNs now, std::vector<StepInput>* ready) {
  const TimeNs stamp = image.trigger_stamp_ns;
  if (Replayed(stamp)) return;
  StampJoiner<Part>::Ready joined;
  Part part;
  part.image = std::move(image);
  if (joiner_.Add(kImage, stamp, std::move(part), now, &joined) != JoinAdded::kAccepted) ++unused_images_;
  Collect(std::move(joined), ready);
}

bool StepInputs::Replayed(TimeNs stamp) {
  const bool replayed = skip_through_ && stamp <= *skip_through_;
  replayed_inputs_ += replayed;
  return replayed;
}

void StepInputs::AddOdometry(const Odometry& odometry, uint64_t sequence, std::vector<StepInput>* ready) {
  odometry_received_ = std::max(odometry_received_, sequence);
  // One not newer than the last is dropped.
  if (odometry_.empty() || odometry.stamp_ns > odometry_.back().stamp_ns) {
    odometry_.push_back(odometry);
    while (odometry_.size() > kOdometryKept) odometry_.pop_front();
  }
  Release(ready);
}

void StepInputs::OdometryPublishedThrough(TimeNs stamp, uint64_t samples, std::vector<StepInput>* ready) {
  if (!odometry_through_ || stamp > *odometry_through_) odometry_through_ = stamp;
  odometry_published_ = std::max(odometry_published_, samples);
  Release(ready);
}

void StepInputs::Poll(TimeNs now, std::vector<StepInput>* ready) {
  StampJoiner<Part>::Ready joined;
  joiner_.Poll(now, &joined);
  Collect(std::move(joined), ready);
}

void StepInputs::Collect(StampJoiner<Part>::Ready joined, std::vector<StepInput>* ready) {
  for (Joined<Part>& j : joined) {
    if (!j.parts[kHypotheses]) {  // an image alone: nothing to step
      ++unused_images_;
      continue;
    }
    StepInput input;
    input.stamp = j.stamp_ns;
    input.hypotheses = std::move(j.parts[kHypotheses]->hypotheses);
    if (j.parts[kImage]) input.ground = std::move(j.parts[kImage]->image);
    held_.push_back(std::move(input));
  }
  Release(ready);
}

void StepInputs::Release(std::vector<StepInput>* ready) {
  const bool wait = config_.pacing() == config::LOCKSTEP && !config_.odometry_node().empty();
  // The source's progress and its samples travel on two topics: either may come first.
  const bool all_in = odometry_received_ >= odometry_published_;
  while (!held_.empty() && (!wait || (all_in && odometry_through_ && *odometry_through_ >= held_.front().stamp))) {
    StepInput input = std::move(held_.front());
    held_.pop_front();
    input.odometry = OdometryAt(input.stamp);
    ready->push_back(std::move(input));
  }
}

std::string StepInputs::Waiting() const {
  std::string out;
  if (joiner_.pending() > 0) out += std::to_string(joiner_.pending()) + " instant(s) waiting for their hypotheses or image";
  if (!held_.empty()) {
    if (!out.empty()) out += "; ";
    out += "instant " + std::to_string(held_.front().stamp) + " waiting for the odometry: source through " +
           (odometry_through_ ? std::to_string(*odometry_through_) : std::string("none")) + ", samples " +
           std::to_string(odometry_received_) + " of " + std::to_string(odometry_published_);
  }
  return out;
}

std::optional<Odometry> StepInputs::OdometryAt(TimeNs stamp) const {
  for (auto it = odometry_.rbegin(); it != odometry_.rend(); ++it) {
    if (it->stamp_ns > stamp) continue;
    if (stamp - it->stamp_ns > FromSeconds(config_.odometry_max_age_s())) return std::nullopt;
    return *it;
  }
  return std::nullopt;
}

}  // namespace asparagus::tracker
