#include "sim/gige/lockstep_trigger.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>

#include "common/contract_msgs.h"
#include "common/diagnostics.h"
#include "common/lockstep.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"

namespace asparagus::sim::gige {
namespace {

constexpr const char* kComponent = "sim_serve";
constexpr TimeNs kWaitNote = 10 * kNsPerSecond;

LockstepOptions GateOptions(const LockstepTriggerOptions& o) {
  LockstepOptions g;
  for (const std::string& id : o.camera_ids) {
    const std::string node = "camera_node/" + id;
    g.instant_nodes.push_back(node);
    g.calibration_users.push_back(node);
    if (o.calib_node) g.feature_senders.push_back(node);
  }
  g.instant_nodes.push_back("fusion_node");
  g.instant_nodes.push_back("tracker_node");
  g.calibration_users.push_back("fusion_node");
  if (o.calib_node) g.feature_receiver = g.calibrator = "calib_node";
  g.odometry_node = o.odometry_node;
  g.ready_nodes = o.ready_nodes;
  return g;
}

// The gate and what the DDS callbacks tell it, waited on by the trigger loop.
class Driver {
 public:
  explicit Driver(const LockstepTriggerOptions& options)
      : options_(options),
        gate_(GateOptions(options)),
        participant_(options.domain_id, "sim_serve"),
        triggers_(participant_),
        diagnostics_(participant_, kComponent, "simulated rig"),
        progress_(participant_,
                  [this](const auto& msg, const auto&) {
                    std::lock_guard<std::mutex> lock(mutex_);
                    gate_.OnProgress(msg.node(), dds::FromMsg(msg));
                    changed_.notify_all();
                  }),
        calibrations_(participant_, [this](const auto& msg, const auto&) {
          // A malformed one throws here (dds::Reader logs it): the nodes drop it too, so none
          // would ever hold it.
          const RigCalibration calibration = FromMsg(msg);
          std::lock_guard<std::mutex> lock(mutex_);
          gate_.OnCalibration(calibration.version, calibration.apply_from_ns);
          changed_.notify_all();
        }) {}

  // Waits until `condition` holds (under the lock), or the stall timeout passed (counted,
  // logged). False on a shutdown.
  template <class Condition>
  bool Wait(const Condition& condition, const std::string& what, TimeNs stamp) {
    std::unique_lock<std::mutex> lock(mutex_);
    const TimeNs start = MonotonicNow(), deadline = start + FromSeconds(options_.stall_timeout_s);
    TimeNs next_note = start + kWaitNote;
    while (!condition()) {
      if (ShutdownRequested()) return false;
      if (const TimeNs now = MonotonicNow(); now >= next_note) {
        // A long wait says why long before the stall timeout (a run_system.sh stall is 900 s).
        next_note += kWaitNote;
        LogInfo(kComponent, "lockstep: for ", std::lround(ToSeconds(now - start)), " s: ", what, ": ", gate_.Waiting(stamp));
      }
      if (MonotonicNow() >= deadline) {
        ++report_.stalls;
        last_stall_ = what + ": " + gate_.Waiting(stamp);
        LogError(kComponent, "lockstep: ", options_.stall_timeout_s, " s waiting for ", last_stall_,
                 "; going on without it (stall ", report_.stalls, ")");
        return true;
      }
      changed_.wait_for(lock, std::chrono::milliseconds(100));
      Report(false);
    }
    return true;
  }

  // The final report: the monitor ends a lockstep run once it has it.
  void ReportNow() {
    std::lock_guard<std::mutex> lock(mutex_);
    Report(true);
  }

  void Announce(int64_t index, TimeNs stamp, const std::vector<bool>& delivers) {
    asparagus_msgs::msg::Trigger m;
    m.header().stamp(ToMsgTime(stamp));
    m.index(static_cast<uint64_t>(index));
    for (size_t c = 0; c < delivers.size(); ++c) {
      if (delivers[c]) m.camera_ids().push_back(options_.camera_ids[c]);
    }
    triggers_.Write(m);
  }

  const LockstepGate& gate() const { return gate_; }
  LockstepTriggerReport& report() { return report_; }

 private:
  // Under mutex_.
  void Report(bool now_or_never) {
    const TimeNs now = MonotonicNow();
    if (now < next_report_ && !now_or_never) return;
    next_report_ = now + kNsPerSecond;
    dds::DiagnosticValues v;
    v.Add("pacing", std::string("lockstep")).Add("triggers_fired", report_.triggers).Add("lockstep_stalls", report_.stalls);
    v.Add("last_stall", last_stall_);
    diagnostics_.Publish(WallClockNow(), report_.stalls > 0 ? dds::Health::kWarn : dds::Health::kOk,
                         report_.stalls > 0 ? "lockstep stalled: " + last_stall_ : "lockstep", v);
  }

  const LockstepTriggerOptions& options_;
  std::mutex mutex_;
  std::condition_variable changed_;
  LockstepGate gate_;
  dds::Participant participant_;
  dds::Writer<topics::Triggers> triggers_;
  dds::DiagnosticsPublisher diagnostics_;
  dds::Reader<topics::Progress> progress_;
  dds::Reader<topics::Calibration> calibrations_;
  LockstepTriggerReport report_;
  std::string last_stall_;
  TimeNs next_report_ = 0;
};

}  // namespace

LockstepTriggerReport DriveLockstep(CameraServer& server, const FrameProvider& frames,
                                    const LockstepTriggerOptions& options,
                                    const std::function<void()>& on_first_trigger) {
  dds::LoadProfiles(options.profiles);
  Driver driver(options);
  if (!driver.Wait([&] { return driver.gate().Ready() && server.AllStreamed(); }, "the processes to start", 0)) {
    return driver.report();
  }
  on_first_trigger();
  const int64_t n = frames.TriggerCount();
  for (int64_t k = 0; k < n; ++k) {
    const TimeNs stamp = frames.TriggerStamp(k);
    if (k > 0) {
      const TimeNs previous = frames.TriggerStamp(k - 1);
      if (!driver.Wait([&] { return driver.gate().Finished(previous); }, "trigger " + std::to_string(k - 1), previous)) {
        return driver.report();
      }
    }
    driver.Announce(k, stamp, server.Delivers(k));
    if (!driver.Wait([&] { return driver.gate().MayFire(stamp); }, "trigger " + std::to_string(k), stamp)) {
      return driver.report();
    }
    server.Release(k);
    ++driver.report().triggers;
  }
  const TimeNs last = frames.TriggerStamp(n - 1);
  driver.Wait([&] { return driver.gate().Finished(last); }, "the last trigger", last);
  driver.ReportNow();
  // Until the run ends: the final report must reach the monitor, which ends the run on it.
  while (!WaitForShutdown(std::chrono::milliseconds(100))) {
  }
  return driver.report();
}

}  // namespace asparagus::sim::gige
