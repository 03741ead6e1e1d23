// Between calib_node's features topic and the calibrator: the check of every camera's features,
// their join into trigger instants, the queue of complete instants for the solve thread with its
// feed-rate limit, and what the node reports of all this (its progress, for lockstep pacing, and
// the status its diagnostics publish). Pure (the caller's clock is an argument) and not
// thread-safe: calib_node holds one mutex around its Feeder and runs the calibrator outside it.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibrator.h"
#include "common/config/rig.pb.h"
#include "common/features.h"
#include "common/lockstep.h"
#include "common/time.h"

namespace asparagus::calib {

class InstantAssembler;

// Complete instants waiting for the solve thread, at most `capacity`: beyond it the oldest goes
// (counted), so a stalled solve can never grow memory.
class InstantQueue {
 public:
  explicit InstantQueue(size_t capacity) : capacity_(capacity) {}
  // Returns the camera messages of the instants it dropped to make room.
  uint64_t Push(InstantFeatures instant);
  std::optional<InstantFeatures> Pop();
  bool empty() const { return queue_.empty(); }
  uint64_t overflow() const { return overflow_; }

 private:
  size_t capacity_;
  std::deque<InstantFeatures> queue_;
  uint64_t overflow_ = 0;
};

// A solve takes instants_per_solve instants; instants closer in time than solves at solve_rate_hz
// allow are skipped, by trigger stamp (so a replay skips the same ones). The interval is
// min_feed_interval_fraction (0.9: camera_node's frame grid rounds its feature period) of
// 1 / (solve_rate_hz * instants_per_solve).
TimeNs MinFeedInterval(const config::CalibNodeConfig& config);

class FeedLimit {
 public:
  // `resume_from`: the last instant of a persisted calibration. A restarted node then skips what its
  // predecessor fed, which the writers' history delivers again, and admits what the predecessor
  // would have; an instant that was not redelivered and is older than `resume_from` (another drive
  // on the same clock, a clock set back) starts the limit afresh.
  explicit FeedLimit(TimeNs min_interval_ns, std::optional<TimeNs> resume_from = std::nullopt)
      : min_interval_ns_(min_interval_ns), last_fed_(resume_from), resuming_(resume_from.has_value()) {}
  // True (and the stamp is the last fed) unless it follows the last fed by less than the interval.
  // `redelivered`: its features were written before this process started.
  bool Admit(TimeNs stamp_ns, bool redelivered = false);

 private:
  TimeNs min_interval_ns_;
  std::optional<TimeNs> last_fed_;
  bool resuming_;  // no instant admitted since the start from a persisted calibration
};

// The counters of the features' path, for the diagnostics.
struct FeatureCounters {
  uint64_t received = 0;
  uint64_t dropped = 0;    // refused by the checks
  uint64_t late = 0;       // for an instant already gone on
  uint64_t duplicate = 0;  // a camera's second features of one instant
  std::string last_dropped_reason;
  uint64_t instants_complete = 0;
  uint64_t instants_incomplete = 0;  // gone on without some camera
  uint64_t queue_overflow = 0;
};

// What the diagnostics report of the solves.
struct SolveStatus {
  Diagnostics calibrator;
  uint32_t version = 0;
  Quality quality;
  std::string last_result;  // the last solve's message (accepted or rejected)
  bool last_rejected = false;
  uint64_t instants_fed = 0;
  uint64_t instants_skipped = 0;  // above the feed rate
  double last_solve_ms = 0;
  std::string persist_problem;  // of the last accepted calibration; empty: persisted
};

enum class Health { kOk, kWarn, kError };
struct StatusSummary {
  Health health = Health::kOk;
  std::string message;
};
// Error when the last accepted calibration could not be persisted, warning after a rejected solve
// or while only the nominal calibration is held.
StatusSummary Summarise(const SolveStatus& status);
// The worst camera pair's median epipolar error at the last instant, pixels (0: none).
double WorstEpipolarPx(const SolveStatus& status);

class Feeder {
 public:
  // `calibrator`: as it starts (its version is the progress's first; the feed limit resumes from a
  // persisted calibration's stamp: FeedLimit); `published_at_start`: its persisted calibration was
  // published (the first output).
  Feeder(const config::CalibNodeConfig& config, const config::Rig& rig, const Calibrator& calibrator,
         bool published_at_start);
  ~Feeder();

  // What became of a features message: joined into its instant, or consumed here (no instant will
  // carry it through the solver) as refused by the checks (counters().last_dropped_reason says
  // why), late or a duplicate; the progress then advanced.
  enum class Arrival { kJoined, kRefused, kLate, kDuplicate };
  // A features message refused before conversion (CheckEncoding's problem).
  Arrival Refuse(std::string problem);
  // A camera's features: checked, then joined by trigger stamp; complete instants (and, REALTIME,
  // those whose wait ran out) queue for the solve. `redelivered`: written before this process
  // started (the writers' history), which the feed limit's resumption needs to know.
  Arrival Add(CameraFeatures features, TimeNs now, bool redelivered = false);
  // Releases the instants whose wait ran out (REALTIME).
  void Poll(TimeNs now);

  bool HasQueued() const { return !queue_.empty(); }
  // The oldest queued instant (HasQueued() must hold). False when the feed rate skips it: it is
  // then consumed and the progress advanced; true when *instant is for the calibrator.
  bool Take(InstantFeatures* instant);
  // After the calibrator took `instant`; persist_problem: of an accepted calibration.
  void Fed(const InstantFeatures& instant, const Update& update, const Calibrator& calibrator, double solve_ms,
           const std::string& persist_problem);

  // The last instant through the solver, feature messages consumed (through the solver, refused,
  // late, duplicate or dropped from a full queue), calibrations published, the version held.
  const NodeProgress& progress() const { return progress_; }
  const SolveStatus& status() const { return status_; }
  FeatureCounters counters() const;

 private:
  void Queue(std::vector<InstantFeatures> ready);
  void Snapshot(const Calibrator& calibrator);

  RigCameras cameras_;
  std::unique_ptr<InstantAssembler> assembler_;
  InstantQueue queue_;
  FeedLimit limit_;
  std::set<TimeNs> redelivered_;  // stamps of redelivered features not yet taken
  FeatureCounters counters_;
  SolveStatus status_;
  NodeProgress progress_;
};

}  // namespace asparagus::calib
