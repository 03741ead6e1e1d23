#include "calib_node/feeder.h"

#include <algorithm>
#include <utility>

#include "calib_node/feature_check.h"
#include "calib_node/internal/instant_assembler.h"

namespace asparagus::calib {

uint64_t InstantQueue::Push(InstantFeatures instant) {
  uint64_t dropped_messages = 0;
  if (queue_.size() >= capacity_) {
    dropped_messages = queue_.front().cameras.size();
    queue_.pop_front();
    ++overflow_;
  }
  queue_.push_back(std::move(instant));
  return dropped_messages;
}

std::optional<InstantFeatures> InstantQueue::Pop() {
  if (queue_.empty()) return std::nullopt;
  InstantFeatures instant = std::move(queue_.front());
  queue_.pop_front();
  return instant;
}

TimeNs MinFeedInterval(const config::CalibNodeConfig& config) {
  return FromSeconds(config.min_feed_interval_fraction() /
                     (config.solve_rate_hz() * std::max(1u, config.solve().instants_per_solve())));
}

bool FeedLimit::Admit(TimeNs stamp_ns, bool redelivered) {
  const bool afresh = resuming_ && !redelivered && stamp_ns < *last_fed_;
  if (!afresh && last_fed_ && stamp_ns - *last_fed_ < min_interval_ns_) return false;
  last_fed_ = stamp_ns;
  resuming_ = false;
  return true;
}

StatusSummary Summarise(const SolveStatus& s) {
  StatusSummary out;
  out.message = s.calibrator.state + ", calibration version " + std::to_string(s.version);
  if (!s.persist_problem.empty()) {
    out.health = Health::kError;
    out.message += "; not persisted: " + s.persist_problem;
  } else if (s.last_rejected) {
    out.health = Health::kWarn;
    out.message += "; " + s.last_result;
  } else if (s.version == 0) {
    out.health = Health::kWarn;
    out.message += " (nominal)";
  }
  return out;
}

double WorstEpipolarPx(const SolveStatus& s) {
  double worst = 0;
  for (const PairError& e : s.calibrator.last_epipolar) worst = std::max(worst, e.median_px);
  return worst;
}

Feeder::Feeder(const config::CalibNodeConfig& config, const config::Rig& rig, const Calibrator& calibrator,
               bool published_at_start)
    : cameras_(CamerasOf(rig)),
      assembler_(std::make_unique<InstantAssembler>(cameras_.ids, config.pacing(), FromSeconds(config.instant_wait_s()),
                                                    static_cast<int>(config.max_pending_instants()))),
      queue_(config.max_queued_instants()),
      limit_(MinFeedInterval(config), calibrator.current().version > 0
                                          ? std::optional<TimeNs>(calibrator.current().stamp_ns)
                                          : std::nullopt) {
  Snapshot(calibrator);
  progress_.calibration_version = status_.version;
  progress_.outputs = published_at_start ? 1 : 0;
}

Feeder::~Feeder() = default;

Feeder::Arrival Feeder::Refuse(std::string problem) {
  ++counters_.received;
  ++counters_.dropped;
  counters_.last_dropped_reason = std::move(problem);
  ++progress_.inputs;
  return Arrival::kRefused;
}

Feeder::Arrival Feeder::Add(CameraFeatures features, TimeNs now, bool redelivered) {
  std::string problem = CheckFeatures(features, cameras_);
  if (!problem.empty()) return Refuse(std::move(problem));
  if (redelivered) redelivered_.insert(features.stamp_ns);
  std::vector<InstantFeatures> ready;
  const InstantAssembler::Added added = assembler_->Add(std::move(features), now, &ready);
  Queue(std::move(ready));
  switch (added) {
    case InstantAssembler::Added::kAccepted:
      ++counters_.received;
      return Arrival::kJoined;
    case InstantAssembler::Added::kLate:
      ++counters_.late;
      break;
    case InstantAssembler::Added::kDuplicate:
      ++counters_.duplicate;
      break;
    case InstantAssembler::Added::kUnknownCamera:  // CheckFeatures refuses it first
      return Refuse("unknown camera");
  }
  ++counters_.received;
  ++progress_.inputs;
  return added == InstantAssembler::Added::kLate ? Arrival::kLate : Arrival::kDuplicate;
}

void Feeder::Poll(TimeNs now) {
  std::vector<InstantFeatures> ready;
  assembler_->Poll(now, &ready);
  Queue(std::move(ready));
}

void Feeder::Queue(std::vector<InstantFeatures> ready) {
  for (InstantFeatures& instant : ready) progress_.inputs += queue_.Push(std::move(instant));
}

bool Feeder::Take(InstantFeatures* instant) {
  *instant = *queue_.Pop();
  const bool redelivered = redelivered_.count(instant->stamp_ns) > 0;
  redelivered_.erase(redelivered_.begin(), redelivered_.upper_bound(instant->stamp_ns));
  if (limit_.Admit(instant->stamp_ns, redelivered)) return true;
  ++status_.instants_skipped;
  progress_.stamp_ns = instant->stamp_ns;
  progress_.inputs += instant->cameras.size();
  return false;
}

void Feeder::Fed(const InstantFeatures& instant, const Update& update, const Calibrator& calibrator, double solve_ms,
                 const std::string& persist_problem) {
  ++status_.instants_fed;
  Snapshot(calibrator);
  progress_.stamp_ns = instant.stamp_ns;
  progress_.inputs += instant.cameras.size();
  progress_.calibration_version = status_.version;
  if (update.kind == Update::Kind::kAccepted) ++progress_.outputs;
  if (update.kind == Update::Kind::kBuffered) return;
  status_.last_result = update.message;
  status_.last_rejected = update.kind == Update::Kind::kRejected;
  status_.last_solve_ms = solve_ms;
  if (update.kind == Update::Kind::kAccepted) status_.persist_problem = persist_problem;
}

void Feeder::Snapshot(const Calibrator& calibrator) {
  status_.calibrator = calibrator.diagnostics();
  status_.version = calibrator.current().version;
  status_.quality = calibrator.current().quality;
}

FeatureCounters Feeder::counters() const {
  FeatureCounters c = counters_;
  c.instants_complete = assembler_->complete();
  c.instants_incomplete = assembler_->incomplete();
  c.queue_overflow = queue_.overflow();
  return c;
}

}  // namespace asparagus::calib
