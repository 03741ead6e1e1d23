// calib_node CONFIG: the rig's online calibration process (issue 7). Groups the cameras' sparse
// features (rt/asparagus/calib_features) by trigger instant, feeds them to the calibration library
// on a thread of its own, publishes every accepted calibration (rt/asparagus/calibration, reliable,
// transient local, keep last 1), keeps the last good one on disk and reports on rt/diagnostics.
//
// Versions: only calibrations with version >= 1 are ever published, i.e. the one persisted by an
// earlier run (republished at start, so late joiners get it) and the ones accepted since. Version
// 0 is the rig config's nominal calibration, which every node already has from the rig config; to
// publish it would announce a calibration that nobody computed.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "calib_node/calibrator.h"
#include "calib_node/instant_assembler.h"
#include "common/config.h"
#include "common/dds.h"
#include "common/feature_msgs.h"
#include "common/diagnostics.h"
#include "common/features.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/topics.h"

namespace asparagus::calib {
namespace {

constexpr const char* kComponent = "calib_node";

// A malformed message's problem, or empty. Keypoints are checked because one NaN would poison
// the undistortion and the bundle adjustment.
std::string CheckFeatures(const asparagus_msgs::msg::CalibFeatures& m, const std::map<std::string, CameraModel>& models) {
  const auto it = models.find(m.camera_id());
  if (it == models.end()) return "unknown camera '" + m.camera_id() + "'";
  const std::string who = "camera '" + m.camera_id() + "': ";
  if (m.descriptor_type() != "orb" || m.descriptor_bytes() != 32) {
    return who + "descriptors '" + m.descriptor_type() + "' of " + std::to_string(m.descriptor_bytes()) +
           " bytes (need 'orb' of 32)";
  }
  if (m.descriptors().size() != m.keypoints().size() * m.descriptor_bytes()) {
    return who + std::to_string(m.keypoints().size()) + " keypoints but " + std::to_string(m.descriptors().size()) +
           " descriptor bytes (need " + std::to_string(m.keypoints().size() * m.descriptor_bytes()) + ")";
  }
  const CameraModel& model = it->second;
  if (static_cast<int>(m.image_width_px()) != model.width_px || static_cast<int>(m.image_height_px()) != model.height_px) {
    return who + "image " + std::to_string(m.image_width_px()) + "x" + std::to_string(m.image_height_px()) +
           " differs from the rig config's " + std::to_string(model.width_px) + "x" + std::to_string(model.height_px);
  }
  for (size_t k = 0; k < m.keypoints().size(); ++k) {
    const auto& p = m.keypoints()[k];
    const bool finite = std::isfinite(p.x_px()) && std::isfinite(p.y_px()) && std::isfinite(p.size_px()) &&
                        std::isfinite(p.angle_rad()) && std::isfinite(p.response());
    const bool inside = p.x_px() >= -0.5f && p.y_px() >= -0.5f && p.x_px() <= model.width_px - 0.5f &&
                        p.y_px() <= model.height_px - 0.5f;
    if (!finite || !inside) {
      return who + "keypoint " + std::to_string(k) + " at (" + std::to_string(p.x_px()) + ", " +
             std::to_string(p.y_px()) + ") is " + (finite ? "outside the image" : "not finite");
    }
  }
  return "";
}

// Every camera's intrinsics come from the rig config (calib_node calibrates extrinsics only).
// `apply_from`: the first trigger instant it applies to.
asparagus_msgs::msg::RigCalibration ToMsg(const Calibration& c, const config::Rig& rig, TimeNs apply_from) {
  asparagus_msgs::msg::RigCalibration m;
  m.header().stamp(ToMsgTime(c.stamp_ns));
  m.header().frame_id("rig");
  m.version(c.version);
  m.apply_from(ToMsgTime(apply_from));
  for (const config::Camera& camera : rig.camera()) {
    const CameraPose* pose = c.Find(camera.id());
    asparagus_msgs::msg::CameraCalibration mc;
    mc.camera_id(camera.id());
    mc.width_px(camera.width_px());
    mc.height_px(camera.height_px());
    mc.fx_px(camera.intrinsics().fx_px());
    mc.fy_px(camera.intrinsics().fy_px());
    mc.cx_px(camera.intrinsics().cx_px());
    mc.cy_px(camera.intrinsics().cy_px());
    for (int i = 0; i < 5; ++i) mc.distortion()[static_cast<size_t>(i)] = camera.intrinsics().distortion(i);
    mc.T_rig_cam(ToMsgPose(pose->T_rig_cam));
    mc.reprojection_rms_px(pose->reprojection_rms_px);
    m.cameras().push_back(mc);
  }
  m.ground_plane().frame_id("rig");
  m.ground_plane().a(c.ground_plane.a);
  m.ground_plane().b(c.ground_plane.b);
  m.ground_plane().c(c.ground_plane.c);
  m.ground_plane().residual_rms_m(c.quality.plane_residual_mm * 1e-3);
  m.ground_plane().points_used(static_cast<uint32_t>(c.quality.ground_points));
  m.reprojection_rms_px(c.quality.reprojection_rms_px);
  return m;
}

// The persisted calibration, if the file holds a usable one; *problem says why a present file was
// not used (never fatal: the node then starts from the nominal calibration).
std::optional<Calibration> LoadState(const std::string& path, const config::Rig& rig, std::string* problem) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) {
    *problem = path + ": cannot be read";
    return std::nullopt;
  }
  Result<Calibration> loaded = LoadCalibration(text.str(), path, rig);
  if (!loaded.ok()) {
    *problem = loaded.reason();
    return std::nullopt;
  }
  if (loaded.value().version == 0) {
    *problem = path + ": holds version 0 (the nominal calibration), not a solved one";
    return std::nullopt;
  }
  return loaded.value();
}

// Write to a temporary file in the same folder, flush it to the disk, rename over the old one: a
// power cut (usual on a harvester) leaves the old or the new calibration, never half of one.
// Returns the problem, or empty.
std::string Persist(const std::string& path, const Calibration& calibration) {
  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  const std::string tmp = path + ".tmp";
  const std::string text = SaveCalibration(calibration);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + std::strerror(errno);
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string problem = tmp + ": " + std::strerror(errno);
      ::close(fd);
      return problem;
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  const std::string sync_problem = synced ? "" : tmp + ": fsync: " + std::strerror(errno);
  ::close(fd);
  if (!synced) return sync_problem;
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return path + ": rename: " + std::strerror(errno);
  return "";
}

// What the diagnostics report of the solve thread's work (copied out under a mutex).
struct SolveStatus {
  Diagnostics calibrator;
  uint32_t version = 0;
  Quality quality;
  std::string last_result;  // the last solve's message (accepted or rejected)
  bool last_rejected = false;
  uint64_t instants_fed = 0;
  uint64_t instants_skipped = 0;  // above the feed rate that solve_rate_hz allows
  double last_solve_ms = 0;
  std::string persist_problem;
};

int Run(const std::string& config_path) {
  const auto config = LoadConfig<config::CalibNodeConfig>(config_path);
  const config::Rig rig = LoadRig(ResolveConfigPath(config_path, config.rig_file()));
  const std::string state_file = ResolveConfigPath(config_path, config.state_file());
  std::map<std::string, CameraModel> models;
  for (const config::Camera& c : rig.camera()) models[c.id()] = ToCameraModel(c);

  std::string state_problem;
  const std::optional<Calibration> persisted = LoadState(state_file, rig, &state_problem);
  if (!state_problem.empty()) LogWarn(kComponent, "state file ignored, starting from the nominal calibration: ", state_problem);
  std::optional<Calibrator> calibrator;
  try {
    calibrator.emplace(rig, config.solve(), persisted);
  } catch (const std::invalid_argument& e) {
    // Checked here because it relates the solve options to the rig file.
    throw ConfigError(config_path + ": solve: " + e.what() + "\n");
  }

  dds::LoadProfiles(config.dds(), config_path);
  dds::Participant participant(config.dds().domain_id(), "calib_node");
  dds::Writer<topics::Calibration> calibration_writer(participant);
  dds::DiagnosticsPublisher diagnostics(participant, "calib_node", "central");
  dds::ProgressPublisher progress_publisher(participant, "calib_node");
  const TimeNs apply_delay = FromSeconds(config.apply_delay_s());

  std::mutex status_mutex;
  SolveStatus status;
  auto snapshot = [&] {
    status.calibrator = calibrator->diagnostics();
    status.version = calibrator->current().version;
    status.quality = calibrator->current().quality;
  };
  snapshot();
  if (persisted) {
    calibration_writer.Write(ToMsg(*persisted, rig, 0));
    LogInfo(kComponent, "published the persisted calibration version ", persisted->version, " from ", state_file);
  } else if (state_problem.empty()) {
    LogInfo(kComponent, "no state file ", state_file, ": calibrating from the nominal calibration (not published)");
  }

  // What the progress reports (under status_mutex): the last instant through the solver, feature
  // messages consumed (through the solver, or dropped), calibrations published.
  NodeProgress progress;
  progress.calibration_version = status.version;
  progress.outputs = persisted ? 1 : 0;
  auto publish_progress = [&] { progress_publisher.Publish(progress); };

  // Complete instants, solved on their own thread so that the DDS callbacks never wait on Ceres.
  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<InstantFeatures> queue;
  bool stop = false;
  uint64_t queue_overflow = 0;
  auto enqueue = [&](std::vector<InstantFeatures> ready) {
    if (ready.empty()) return;
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      for (InstantFeatures& i : ready) {
        if (queue.size() >= config.max_queued_instants()) {
          {
            std::lock_guard<std::mutex> status_lock(status_mutex);
            progress.inputs += queue.front().cameras.size();
          }
          queue.pop_front();
          ++queue_overflow;
        }
        queue.push_back(std::move(i));
      }
    }
    queue_cv.notify_one();
  };

  // A solve takes instants_per_solve instants; instants closer in time than allows solves at
  // solve_rate_hz are skipped (by trigger stamp, so a replay skips the same ones). The 10 % margin
  // absorbs camera_node's frame-grid rounding of its feature period.
  const TimeNs min_feed_interval =
      FromSeconds(0.9 / (config.solve_rate_hz() * std::max(1u, config.solve().instants_per_solve())));
  std::thread solver([&] {
    std::optional<TimeNs> last_fed;
    for (;;) {
      InstantFeatures instant;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_cv.wait(lock, [&] { return stop || !queue.empty(); });
        if (stop) return;
        instant = std::move(queue.front());
        queue.pop_front();
      }
      if (last_fed && instant.stamp_ns - *last_fed < min_feed_interval) {
        std::lock_guard<std::mutex> lock(status_mutex);
        ++status.instants_skipped;
        progress.stamp_ns = instant.stamp_ns;
        progress.inputs += instant.cameras.size();
        publish_progress();
        continue;
      }
      last_fed = instant.stamp_ns;
      const TimeNs t0 = MonotonicNow();
      const Update update = calibrator->AddInstant(instant);
      const double solve_ms = ToSeconds(MonotonicNow() - t0) * 1e3;
      std::string persist_problem;
      if (update.kind == Update::Kind::kAccepted) {
        const Calibration& current = calibrator->current();
        calibration_writer.Write(ToMsg(current, rig, instant.stamp_ns + apply_delay));
        LogInfo(kComponent, "published ", update.message, " (solve ", solve_ms, " ms)");
        persist_problem = Persist(state_file, current);
        if (!persist_problem.empty()) LogError(kComponent, "calibration not persisted: ", persist_problem);
      } else if (update.kind == Update::Kind::kRejected) {
        LogWarn(kComponent, update.message);
      }
      std::lock_guard<std::mutex> lock(status_mutex);
      ++status.instants_fed;
      snapshot();
      progress.stamp_ns = instant.stamp_ns;
      progress.inputs += instant.cameras.size();
      progress.calibration_version = status.version;
      if (update.kind == Update::Kind::kAccepted) ++progress.outputs;
      publish_progress();
      if (update.kind != Update::Kind::kBuffered) {
        status.last_result = update.message;
        status.last_rejected = update.kind == Update::Kind::kRejected;
        status.last_solve_ms = solve_ms;
        if (update.kind == Update::Kind::kAccepted) status.persist_problem = persist_problem;
      }
    }
  });
  struct Joiner {
    std::function<void()> f;
    ~Joiner() { f(); }
  } join_solver{[&] {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      stop = true;
    }
    queue_cv.notify_one();
    solver.join();
  }};

  std::mutex assembler_mutex;  // the assembler and the counters below
  std::vector<std::string> camera_ids;
  for (const config::Camera& c : rig.camera()) camera_ids.push_back(c.id());
  InstantAssembler assembler(camera_ids, config.pacing(), FromSeconds(config.instant_wait_s()),
                             static_cast<int>(config.max_pending_instants()));
  uint64_t received = 0, dropped = 0, late = 0, duplicate = 0;
  std::string last_dropped;
  Throttle drop_log(kNsPerSecond);
  dds::Reader<topics::CalibFeatures> features(participant, [&](const auto& msg, const auto&) {
    const std::string problem = CheckFeatures(msg, models);
    std::vector<InstantFeatures> ready;
    {
      std::lock_guard<std::mutex> lock(assembler_mutex);
      ++received;
      bool consumed = true;  // refused here: no instant will carry it through the solver
      if (!problem.empty()) {
        ++dropped;
        last_dropped = problem;
      } else {
        const InstantAssembler::Added added = assembler.Add(FromMsg(msg), MonotonicNow(), &ready);
        if (added == InstantAssembler::Added::kLate) ++late;
        if (added == InstantAssembler::Added::kDuplicate) ++duplicate;
        consumed = added != InstantAssembler::Added::kAccepted;
      }
      if (consumed) {
        std::lock_guard<std::mutex> status_lock(status_mutex);
        ++progress.inputs;
        publish_progress();
      }
    }
    uint64_t held = 0;
    if (!problem.empty() && drop_log.Allow(MonotonicNow(), &held)) {
      LogWarn(kComponent, "features dropped: ", problem, " (", held, " more not shown)");
    }
    enqueue(std::move(ready));
  });

  if (config.pacing() == config::LOCKSTEP &&
      !dds::WaitUntilMatched([&] { return features.MatchedWriters() >= rig.camera_size(); }, kComponent,
                             "every camera's features writer (lockstep)")) {
    return 0;
  }
  {
    std::lock_guard<std::mutex> lock(status_mutex);
    publish_progress();
  }
  LogInfo(kComponent, "started: ", models.size(), " cameras, state file ", state_file, ", current version ",
          persisted ? persisted->version : 0u);
  const TimeNs diagnostics_period = FromSeconds(1 / config.diagnostics_rate_hz());
  TimeNs next_diagnostics = MonotonicNow();
  while (!WaitForShutdown(std::chrono::milliseconds(10))) {
    std::vector<InstantFeatures> ready;
    dds::DiagnosticValues v;
    {
      std::lock_guard<std::mutex> lock(assembler_mutex);
      assembler.Poll(MonotonicNow(), &ready);
      v.Add("features_received", received)
          .Add("features_dropped", dropped)
          .Add("features_late", late)
          .Add("features_duplicate", duplicate)
          .Add("last_dropped_reason", last_dropped)
          .Add("instants_complete", assembler.complete())
          .Add("instants_incomplete", assembler.incomplete());
    }
    enqueue(std::move(ready));
    const TimeNs now = MonotonicNow();
    if (now < next_diagnostics) continue;
    next_diagnostics = now + diagnostics_period;
    SolveStatus s;
    {
      std::lock_guard<std::mutex> lock(status_mutex);
      s = status;
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      v.Add("instants_queue_overflow", queue_overflow);
    }
    v.Add("state", s.calibrator.state)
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
        .Add("persist_problem", s.persist_problem);
    double worst_epipolar_px = 0;
    for (const PairError& e : s.calibrator.last_epipolar) worst_epipolar_px = std::max(worst_epipolar_px, e.median_px);
    v.Add("worst_pair_epipolar_px", worst_epipolar_px);
    dds::Health health = dds::Health::kOk;
    std::string message = s.calibrator.state + ", calibration version " + std::to_string(s.version);
    if (!s.persist_problem.empty()) {
      health = dds::Health::kError;
      message += "; not persisted: " + s.persist_problem;
    } else if (s.last_rejected) {
      health = dds::Health::kWarn;
      message += "; " + s.last_result;
    } else if (s.version == 0) {
      health = dds::Health::kWarn;
      message += " (nominal)";
    }
    diagnostics.Publish(WallClockNow(), health, message, v);
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::calib

int main(int argc, char** argv) {
  return asparagus::RunNodeMain(argc, argv, "calib_node", &asparagus::calib::Run);
}
