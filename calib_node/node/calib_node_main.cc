// calib_node CONFIG: the rig's online calibration process (issue 7). Wires the library to DDS,
// configuration, the state file and time: the cameras' sparse features (rt/asparagus/calib_features)
// go through the Feeder (checks, join by trigger instant, queue, feed rate: calib_node/feeder.h) to
// the Calibrator on a thread of its own; every accepted calibration is published
// (rt/asparagus/calibration, reliable, transient local, keep last 1) and persisted
// (node/state_file.h); the progress goes to rt/asparagus/progress, the status to rt/diagnostics.
//
// Versions: only calibrations with version >= 1 are ever published, i.e. the one persisted by an
// earlier run (republished at start, so late joiners get it) and the ones accepted since. Version
// 0 is the rig config's nominal calibration, which every node already has from the rig config; to
// publish it would announce a calibration that nobody computed.
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "calib_node/calibrator.h"
#include "calib_node/feature_check.h"
#include "calib_node/feeder.h"
#include "calib_node/node/state_file.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/diagnostics.h"
#include "common/feature_msgs.h"
#include "common/log.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/topics.h"

namespace asparagus::calib {
namespace {

constexpr const char* kComponent = "calib_node";

DescriptorEncoding EncodingOf(const asparagus_msgs::msg::CalibFeatures& m) {
  return {m.descriptor_type(), m.descriptor_bytes(), m.keypoints().size(), m.descriptors().size()};
}

dds::DiagnosticValues Values(const FeatureCounters& c, const SolveStatus& s, const std::string& state_file,
                             const std::string& state_problem) {
  dds::DiagnosticValues v;
  v.Add("features_received", c.received)
      .Add("features_dropped", c.dropped)
      .Add("features_late", c.late)
      .Add("features_duplicate", c.duplicate)
      .Add("last_dropped_reason", c.last_dropped_reason)
      .Add("instants_complete", c.instants_complete)
      .Add("instants_incomplete", c.instants_incomplete)
      .Add("instants_queue_overflow", c.queue_overflow)
      .Add("state", s.calibrator.state)
      .Add("calibration_version", static_cast<uint64_t>(s.version))
      .Add("accepted", static_cast<int64_t>(s.calibrator.accepted))
      .Add("rejections", static_cast<int64_t>(s.calibrator.rejections))
      .Add("last_rejection", s.calibrator.last_rejection)
      .Add("last_result", s.last_result)
      .Add("reprojection_rms_px", s.quality.reprojection_rms_px)
      .Add("plane_residual_mm", s.quality.plane_residual_mm)
      .Add("points_used", static_cast<int64_t>(s.quality.points_used))
      .Add("ground_points", static_cast<int64_t>(s.quality.ground_points))
      .Add("instants_fed", s.instants_fed)
      .Add("instants_skipped_rate", s.instants_skipped)
      .Add("features_dropped_by_calibrator", static_cast<int64_t>(s.calibrator.dropped_features))
      .Add("last_solve_ms", s.last_solve_ms)
      .Add("state_file", state_file)
      .Add("state_file_problem", state_problem)
      .Add("persist_problem", s.persist_problem)
      .Add("worst_pair_epipolar_px", WorstEpipolarPx(s));
  return v;
}

dds::Health ToDds(Health h) {
  switch (h) {
    case Health::kOk: return dds::Health::kOk;
    case Health::kWarn: return dds::Health::kWarn;
    default: return dds::Health::kError;
  }
}

// What the solve thread and the DDS callbacks share.
struct Shared {
  std::mutex mutex;  // the Feeder
  std::condition_variable queued;
  bool stop = false;
};

// Where the solve thread's results go.
struct Outputs {
  const config::Rig& rig;
  const std::string& state_file;
  TimeNs apply_delay_ns;
  dds::Writer<topics::Calibration>& calibrations;
  dds::ProgressPublisher& progress;
};

// The solve thread: feeds the queued instants to the calibrator, publishes and persists every
// accepted calibration, and reports the progress.
void RunSolves(const Outputs& out, Shared* shared, Feeder* feeder, Calibrator* calibrator) {
  for (;;) {
    InstantFeatures instant;
    {
      std::unique_lock<std::mutex> lock(shared->mutex);
      shared->queued.wait(lock, [&] { return shared->stop || feeder->HasQueued(); });
      if (shared->stop) return;
      if (!feeder->Take(&instant)) {
        out.progress.Publish(feeder->progress());
        continue;
      }
    }
    const TimeNs t0 = MonotonicNow();
    const Update update = calibrator->AddInstant(instant);
    const double solve_ms = ToSeconds(MonotonicNow() - t0) * 1e3;
    std::string persist_problem;
    if (update.kind == Update::Kind::kAccepted) {
      out.calibrations.Write(
          ToMsg(ToRigCalibration(calibrator->current(), out.rig, instant.stamp_ns + out.apply_delay_ns)));
      LogInfo(kComponent, "published ", update.message, " (solve ", solve_ms, " ms)");
      persist_problem = Persist(out.state_file, calibrator->current());
      if (!persist_problem.empty()) LogError(kComponent, "calibration not persisted: ", persist_problem);
    } else if (update.kind == Update::Kind::kRejected) {
      LogWarn(kComponent, update.message);
    }
    std::lock_guard<std::mutex> lock(shared->mutex);
    feeder->Fed(instant, update, *calibrator, solve_ms, persist_problem);
    out.progress.Publish(feeder->progress());
  }
}

// Throws ConfigError when the solve options contradict the rig (checked here because it relates
// the solve options to the rig file).
Calibrator MakeCalibrator(const std::string& config_path, const config::Rig& rig, const config::CalibSolveOptions& options,
                          const std::optional<Calibration>& persisted) {
  try {
    return Calibrator(rig, options, persisted);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(config_path + ": solve: " + e.what() + "\n");
  }
}

// Every 10 ms, releases the instants whose wait ran out; at diagnostics_rate_hz, reports.
void PollUntilShutdown(const config::CalibNodeConfig& config, const std::string& state_file,
                       const std::string& state_problem, Shared* shared, Feeder* feeder,
                       dds::DiagnosticsPublisher* diagnostics) {
  const TimeNs diagnostics_period = FromSeconds(1 / config.diagnostics_rate_hz());
  TimeNs next_diagnostics = MonotonicNow();
  while (!WaitForShutdown(std::chrono::milliseconds(10))) {
    FeatureCounters counters;
    SolveStatus status;
    {
      std::lock_guard<std::mutex> lock(shared->mutex);
      feeder->Poll(MonotonicNow());
      if (feeder->HasQueued()) shared->queued.notify_one();
      if (MonotonicNow() < next_diagnostics) continue;
      counters = feeder->counters();
      status = feeder->status();
    }
    next_diagnostics = MonotonicNow() + diagnostics_period;
    const StatusSummary summary = Summarise(status);
    diagnostics->Publish(WallClockNow(), ToDds(summary.health), summary.message,
                        Values(counters, status, state_file, state_problem));
  }
}

int Run(const std::string& config_path) {
  const auto config = LoadConfig<config::CalibNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  const std::string state_file = ResolveConfigPath(config_path, config.state_file());
  std::string state_problem;
  const std::optional<Calibration> persisted = LoadState(state_file, rig, &state_problem);
  if (!state_problem.empty()) LogWarn(kComponent, "state file ignored, starting from the nominal calibration: ", state_problem);
  Calibrator calibrator = MakeCalibrator(config_path, rig, config.solve(), persisted);

  dds::LoadProfiles(config.dds(), config_path);
  dds::Participant participant(config.dds().domain_id(), "calib_node");
  dds::Writer<topics::Calibration> calibration_writer(participant);
  dds::DiagnosticsPublisher diagnostics(participant, "calib_node", "central");
  dds::ProgressPublisher progress_publisher(participant, "calib_node");
  if (persisted) {
    calibration_writer.Write(ToMsg(ToRigCalibration(*persisted, rig, 0)));
    LogInfo(kComponent, "published the persisted calibration version ", persisted->version, " from ", state_file);
  } else if (state_problem.empty()) {
    LogInfo(kComponent, "no state file ", state_file, ": calibrating from the nominal calibration (not published)");
  }

  // The feeder under `mutex`; the solves on a thread of their own, outside it, so that the DDS
  // callbacks never wait on Ceres.
  Shared shared;
  std::mutex& mutex = shared.mutex;
  Feeder feeder(config, rig, calibrator, persisted.has_value());
  const RigCameras cameras = CamerasOf(rig);
  const Outputs outputs{rig, state_file, FromSeconds(config.apply_delay_s()), calibration_writer, progress_publisher};
  std::thread solver([&] { RunSolves(outputs, &shared, &feeder, &calibrator); });
  struct Joiner {
    std::function<void()> f;
    ~Joiner() { f(); }
  } join_solver{[&] {
    {
      std::lock_guard<std::mutex> lock(mutex);
      shared.stop = true;
    }
    shared.queued.notify_one();
    solver.join();
  }};

  Throttle drop_log(kNsPerSecond);
  // Features written before this start come from the writers' history (a restart): see FeedLimit.
  const TimeNs started_ns = WallClockNow();
  dds::Reader<topics::CalibFeatures> features(participant, [&](const auto& msg, const auto& info) {
    const bool redelivered = info.source_timestamp.to_ns() < started_ns;
    const std::string encoding_problem = CheckEncoding(msg.camera_id(), EncodingOf(msg), cameras);
    std::string problem;
    {
      std::lock_guard<std::mutex> lock(mutex);
      const Feeder::Arrival arrival =
          encoding_problem.empty() ? feeder.Add(FromMsg(msg), MonotonicNow(), redelivered)
                                   : feeder.Refuse(encoding_problem);
      if (arrival != Feeder::Arrival::kJoined) progress_publisher.Publish(feeder.progress());
      if (arrival == Feeder::Arrival::kRefused) problem = feeder.counters().last_dropped_reason;
      if (feeder.HasQueued()) shared.queued.notify_one();
    }
    uint64_t held = 0;
    if (!problem.empty() && drop_log.Allow(MonotonicNow(), &held)) {
      LogWarn(kComponent, "features dropped: ", problem, " (", held, " more not shown)");
    }
  });

  if (config.pacing() == config::LOCKSTEP &&
      !dds::WaitUntilMatched([&] { return features.MatchedWriters() >= rig.camera_size(); }, kComponent,
                             "every camera's features writer (lockstep)")) {
    return 0;
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    progress_publisher.Publish(feeder.progress());
  }
  LogInfo(kComponent, "started: ", rig.camera_size(), " cameras, state file ", state_file, ", current version ",
          persisted ? persisted->version : 0u);
  PollUntilShutdown(config, state_file, state_problem, &shared, &feeder, &diagnostics);
  return 0;
}

}  // namespace
}  // namespace asparagus::calib

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "calib_node", &asparagus::calib::Run);
}
