// monitor: watches a running system on the simulated bed and, at the end, compares its harvest
// targets with the simulator's ground truth. Prints progress while the run goes on, then a summary
// (decisions against the truth, latencies, each node's figures), and writes summary.txt,
// evaluation.json and bed.png (the bed's ground image with hypotheses, tracks, covariance ellipses
// and targets, like the paper's Fig. 5) into the output folder.
//
// monitor --dataset DIR --stamps FILE --domain N --profiles A.xml,B.xml --out DIR [--timeout-s S]
//         [--pace realtime|lockstep]
// In lockstep pacing (deploy/README.md, "Pacing") it reports itself up on rt/asparagus/progress once
// its readers have found the pipeline's writers, and ends the run once the tracker has finished the
// last trigger and every target it published has arrived.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "common/command_line.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/stats.h"
#include "common/topics.h"
#include "deploy/eval/evaluation.h"
#include "sim/dataset.h"
#include "sim/trigger_schedule.h"

namespace asparagus::eval {
namespace {

constexpr const char* kComponent = "monitor";

constexpr const char* kUsage =
    "usage: monitor --dataset DIR --stamps FILE --domain N --profiles A.xml,B.xml --out DIR [--timeout-s S]\n"
    "               [--pace realtime|lockstep]\n"
    "  Watches a run of the system on the dataset's simulated bed and writes summary.txt, evaluation.json,\n"
    "  targets.csv and bed.png to --out (deploy/README.md). --timeout-s bounds the run (realtime) or, in\n"
    "  lockstep, the time without a new instant at the tracker (default 600 s).\n";

struct Args {
  std::string dataset, stamps, out;
  uint32_t domain = 0;
  std::vector<std::string> profiles;
  double timeout_s = 600;
  bool lockstep = false;
};

const CommandSpec kSpec{{"--dataset", "--stamps", "--out", "--domain", "--timeout-s", "--pace", "--profiles"}};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.dataset = c.Required("--dataset");
  a.stamps = c.Required("--stamps");
  a.out = c.Required("--out");
  ParseDdsOptions(c, &a.profiles, &a.domain);
  a.timeout_s = c.Number("--timeout-s", a.timeout_s);
  const std::string pace = c.Text("--pace", "realtime");
  if (pace != "realtime" && pace != "lockstep") throw UsageError("--pace needs realtime or lockstep, got '" + pace + "'");
  a.lockstep = pace == "lockstep";
  return a;
}

// The dataset frame a trigger of the schedule shows.
int64_t FrameOf(const sim::TriggerSchedule& s, int64_t trigger) {
  return s.frame_indices[static_cast<size_t>(std::max<int64_t>(0, trigger) % s.triggers())];
}

struct Observed {
  std::mutex mutex;
  std::vector<Target> targets;
  // Targets received, by track id and deciding instant: a restarted tracker sends its last step's
  // targets again (it may have died before they went out), and a consumer takes each once.
  std::set<std::pair<uint64_t, TimeNs>> target_keys;
  uint64_t targets_received_again = 0;
  std::vector<TimeNs> target_stamps;
  std::map<int64_t, std::vector<Eigen::Vector2d>> hypotheses_rig;  // by dataset frame
  uint64_t hypotheses = 0, instants = 0;
  int64_t first_trigger = -1, last_trigger = -1;
  // The first instant fused from every camera (reported: a loaded machine delays tiles past the
  // fusion's wait).
  int64_t first_full_trigger = -1;
  RecentPercentiles trigger_to_hypotheses_ms{100000}, trigger_to_target_ms{100000};
  struct TrackState {
    Eigen::Vector2d base_field;  // tracker's field frame
    Eigen::Matrix2d covariance;
    int64_t frame;
  };
  std::map<uint64_t, TrackState> tracks;       // last state per track id
  std::map<int64_t, Pose3> tracker_T_field_rig;  // by dataset frame
  std::vector<std::pair<int64_t, cv::Mat>> images;  // (dataset frame, fused image), decimated
  int64_t last_image_trigger = -100;
  std::map<std::string, std::map<std::string, std::string>> node_figures;
  // Each process's first report: the CPU it spent starting up is left out of its CPU per unit.
  std::map<std::string, std::map<std::string, std::string>> first_figures;
  std::map<std::string, std::string> node_messages;
  NodeProgress tracker;  // the tracker's progress: the last instant stepped, targets published
};

cv::Scalar DecisionColour(int decision) {
  switch (decision) {
    case 1: return {60, 200, 60};   // harvest: green (BGR)
    case 2: return {60, 60, 230};   // discard: red
    case 3: return {40, 200, 230};  // leave: yellow
    default: return {180, 180, 180};
  }
}

// The bed in the truth's field frame at 2 mm per pixel, x to the right.
void DrawBed(const sim::Dataset& dataset, const sim::TriggerSchedule& schedule, Observed& o, const std::string& path) {
  const GroundGrid region = ToGroundGrid(dataset.rig.ground_region());
  const auto& frames = dataset.truth.frame();
  std::map<int64_t, Pose3> truth_pose;
  for (const auto& f : frames) truth_pose[f.frame_index()] = ToPose(f.t_field_rig());
  const int64_t f0 = schedule.frame_indices.front(), f1 = schedule.frame_indices.back();
  const double x0 = truth_pose[f0].translation().x() + region.origin_x_m;
  const double x1 = truth_pose[f1].translation().x() + region.origin_x_m + region.width_px * region.resolution_m_per_px;
  const double y0 = region.origin_y_m, y1 = region.origin_y_m + region.height_px * region.resolution_m_per_px;
  const double res = 0.002;
  const int W = static_cast<int>((x1 - x0) / res), H = static_cast<int>((y1 - y0) / res);
  if (W <= 0 || H <= 0 || W > 20000) return;
  // Field (x, y) -> canvas pixel: u = (x - x0) / res, v = (y1 - y) / res (y up on the picture).
  auto px = [&](const Eigen::Vector2d& p) { return cv::Point2d((p.x() - x0) / res, (y1 - p.y()) / res); };
  cv::Mat mosaic(H, W, CV_8UC1, cv::Scalar(0));
  for (const auto& [frame, image] : o.images) {
    const Pose3& T = truth_pose[frame];
    // ground-image pixel -> rig (x, y) -> field (x, y) -> canvas.
    const Eigen::Matrix3d A = region.PixelToGround();
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F.topLeftCorner<2, 2>() = T.linear().topLeftCorner<2, 2>();
    F.topRightCorner<2, 1>() = T.translation().head<2>();
    Eigen::Matrix3d C;
    C << 1 / res, 0, -x0 / res, 0, -1 / res, y1 / res, 0, 0, 1;
    const Eigen::Matrix3d M = C * F * A;
    cv::Mat affine = (cv::Mat_<double>(2, 3) << M(0, 0), M(0, 1), M(0, 2), M(1, 0), M(1, 1), M(1, 2));
    cv::Mat warped(H, W, CV_8UC1, cv::Scalar(0));
    cv::warpAffine(image, warped, affine, warped.size(), cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::max(mosaic, warped, mosaic);
  }
  cv::Mat canvas;
  cv::cvtColor(mosaic, canvas, cv::COLOR_GRAY2BGR);
  canvas *= 0.7;
  // Hypotheses (cyan dots).
  for (const auto& [frame, points] : o.hypotheses_rig) {
    const Pose3& T = truth_pose[frame];
    for (const Eigen::Vector2d& p : points) {
      const Eigen::Vector3d f = T * Eigen::Vector3d(p.x(), p.y(), 0);
      cv::circle(canvas, px(f.head<2>()), 1, cv::Scalar(230, 220, 0), cv::FILLED);
    }
  }
  // Tracks: 3-sigma covariance ellipses at their last state, mapped from the tracker's field frame
  // to the truth's through the rig pose of the same frame.
  for (const auto& [id, t] : o.tracks) {
    if (!o.tracker_T_field_rig.count(t.frame)) continue;
    const Pose3 T = truth_pose[t.frame] * o.tracker_T_field_rig[t.frame].inverse();
    const Eigen::Vector3d f = T * Eigen::Vector3d(t.base_field.x(), t.base_field.y(), 0);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(t.covariance);
    const Eigen::Vector2d sd = es.eigenvalues().cwiseMax(0).cwiseSqrt() * 3 / res;
    const double angle = std::atan2(es.eigenvectors()(1, 1), es.eigenvectors()(0, 1)) * 180 / M_PI;
    cv::ellipse(canvas, px(f.head<2>()), cv::Size2d(std::max(2.0, sd(1)), std::max(2.0, sd(0))), -angle, 0, 360,
                cv::Scalar(255, 120, 255), 1, cv::LINE_AA);
  }
  // Truth: standing spears as filled dots in their class colour, lying spears / weeds as crosses.
  for (const auto& obj : dataset.truth.object()) {
    const cv::Point2d p = px({obj.base_field_m().x(), obj.base_field_m().y()});
    if (p.x < 0 || p.x >= W || p.y < 0 || p.y >= H) continue;
    if (obj.harvest_class() == sim::truth::NEVER) {
      cv::drawMarker(canvas, p, cv::Scalar(150, 150, 150), cv::MARKER_CROSS, 8, 1);
    } else {
      cv::circle(canvas, p, 3, DecisionColour(static_cast<int>(obj.harvest_class())), cv::FILLED, cv::LINE_AA);
    }
  }
  // Targets: rings in the decision's colour.
  for (const Target& t : o.targets) {
    const Eigen::Vector3d f = truth_pose[t.frame_index] * t.cut_point_rig;
    cv::circle(canvas, px(f.head<2>()), 9, DecisionColour(t.decision), 2, cv::LINE_AA);
  }
  cv::putText(canvas, "dots: truth (green harvest, red discard, yellow leave; x lying/weed)  rings: targets  "
                      "cyan: hypotheses  magenta: track 3-sigma",
              cv::Point(5, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  cv::imwrite(path, canvas);
}

std::string Figure(const Observed& o, const std::string& node, const std::string& key) {
  auto n = o.node_figures.find(node);
  if (n == o.node_figures.end()) return "-";
  auto k = n->second.find(key);
  return k == n->second.end() ? "-" : k->second;
}

// Issue 36's budget from the nodes' last reports: p50 / p99 of each stage, for the cameras the
// largest of theirs. Distributions per stage, not a breakdown of one instant.
std::string StageBudget(const Observed& o) {
  auto quantiles = [&](const std::string& node, const std::string& key) {
    const std::string a = Figure(o, node, key + "_p50"), b = Figure(o, node, key + "_p99");
    return std::make_pair(a == "-" ? -1.0 : std::strtod(a.c_str(), nullptr), b == "-" ? -1.0 : std::strtod(b.c_str(), nullptr));
  };
  auto largest = [&](const std::string& key) {
    std::pair<double, double> q(-1, -1);
    for (const auto& [name, figures] : o.node_figures) {
      if (name.rfind("camera_node", 0) != 0) continue;
      const auto c = quantiles(name, key);
      q = {std::max(q.first, c.first), std::max(q.second, c.second)};
    }
    return q;
  };
  const std::vector<std::pair<const char*, std::pair<double, double>>> stages = {
      {"capture and queue (trigger to frame in hand)", largest("capture_ms")},
      {"map and warp", largest("map_warp_ms")},
      {"tile conversion and write", largest("publish_ms")},
      {"tile transfer (DDS)", quantiles("fusion_node", "tile_transfer_ms")},
      {"fusion's wait for an instant's tiles", quantiles("fusion_node", "wait_ms")},
      {"fusion", quantiles("fusion_node", "fuse_ms")},
      {"hypotheses transfer (DDS)", quantiles("tracker_node", "hypotheses_transfer_ms")},
      {"tracker step", quantiles("tracker_node", "step_ms")},
  };
  std::string text = "\nLatency per stage, p50 / p99 ms (cameras: the largest of theirs):\n";
  char line[160];
  for (const auto& [stage, q] : stages) {
    if (q.first < 0) {
      std::snprintf(line, sizeof line, "  %-46s not reported\n", stage);
    } else {
      std::snprintf(line, sizeof line, "  %-46s %7.2f / %7.2f\n", stage, q.first, q.second);
    }
    text += line;
  }
  return text;
}

// The process's CPU per unit of work between its first report and its last (each report's
// cpu_s and count agree), so that start-up is left out: what the process costs beside its
// benchmark. The cost including start-up follows in brackets.
std::string CpuPer(const Observed& o, const std::string& node, const std::string& count_key, const char* unit) {
  auto number = [](const std::string& v) { return v == "-" ? -1.0 : std::atof(v.c_str()); };
  const double cpu = number(Figure(o, node, "cpu_s")), count = number(Figure(o, node, count_key));
  if (cpu < 0 || count <= 0) return "";
  double first_cpu = -1, first_count = -1;
  if (auto f = o.first_figures.find(node); f != o.first_figures.end()) {
    if (f->second.count("cpu_s") && f->second.count(count_key)) {
      first_cpu = number(f->second.at("cpu_s"));
      first_count = number(f->second.at(count_key));
    }
  }
  char text[128];
  if (first_cpu >= 0 && count > first_count) {
    std::snprintf(text, sizeof text, "; CPU %.2f ms per %s (%.2f with start-up)",
                  1e3 * (cpu - first_cpu) / (count - first_count), unit, 1e3 * cpu / count);
  } else {
    std::snprintf(text, sizeof text, "; CPU %.2f ms per %s with start-up", 1e3 * cpu / count, unit);
  }
  return text;
}

// The trigger schedule, once known, shared with the readers' threads: in lockstep the dataset's
// own stamps from the start, in realtime sim_serve's stamps file once the cameras start.
class SharedSchedule {
 public:
  void Set(sim::TriggerSchedule s) {
    std::lock_guard<std::mutex> lock(mutex_);
    schedule_ = std::move(s);
  }
  bool Known() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return schedule_.has_value();
  }
  // The dataset frame the trigger at `stamp` shows, the trigger in *trigger; none before the
  // schedule is known or outside it.
  std::optional<int64_t> FrameAt(TimeNs stamp, int64_t* trigger) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!schedule_) return std::nullopt;
    *trigger = schedule_->Trigger(stamp);
    if (*trigger < 0 || *trigger >= schedule_->triggers()) return std::nullopt;
    return FrameOf(*schedule_, *trigger);
  }
  // Once Known().
  const sim::TriggerSchedule& Get() const { return *schedule_; }

 private:
  mutable std::mutex mutex_;
  std::optional<sim::TriggerSchedule> schedule_;
};

// Runs `record(frame, trigger)` under o.mutex when `stamp` is a trigger of the schedule: the
// dataset frame it shows and its index.
template <class Record>
void AtTrigger(const SharedSchedule& schedule, Observed& o, TimeNs stamp, Record record) {
  int64_t trigger = 0;
  const std::optional<int64_t> frame = schedule.FrameAt(stamp, &trigger);
  if (!frame) return;
  std::lock_guard<std::mutex> lock(o.mutex);
  record(*frame, trigger);
}

// Lockstep triggers carry the dataset's own stamps, one lap.
sim::TriggerSchedule LockstepSchedule(const sim::Dataset& dataset) {
  sim::TriggerSchedule s;
  s.lockstep = true;
  for (const sim::DatasetRow& r : dataset.rows) {
    s.frame_indices.push_back(r.frame_index);
    s.stamps.push_back(r.trigger_stamp_ns);
  }
  s.first_stamp_ns = s.stamps.front();
  s.period_ns = FromSeconds(1 / dataset.rig.trigger_rate_hz());
  return s;
}

// The readers of the pipeline's outputs, each filling `o` on the middleware's thread.
struct Subscriptions {
  Subscriptions(dds::Participant& participant, const config::Rig& rig, const SharedSchedule& schedule, Observed& o)
      : targets(participant, [&schedule, &o](const auto& m, const auto&) { OnTarget(FromMsg(m), schedule, o); }),
        hypotheses(participant,
                   [&rig, &schedule, &o](const auto& m, const auto&) {
                     const TimeNs stamp = FromMsgTime(m.header().stamp());
                     AtTrigger(schedule, o, stamp, [&](int64_t frame, int64_t k) {
                       auto& points = o.hypotheses_rig[frame];
                       for (const auto& h : m.hypotheses()) points.emplace_back(h.base_rig().x(), h.base_rig().y());
                       o.hypotheses += m.hypotheses().size();
                       ++o.instants;
                       if (o.first_trigger < 0) o.first_trigger = k;
                       if (o.first_full_trigger < 0 && static_cast<int>(m.camera_ids().size()) == rig.camera_size()) {
                         o.first_full_trigger = k;
                       }
                       o.last_trigger = std::max(o.last_trigger, k);
                       o.trigger_to_hypotheses_ms.Add(ToSeconds(WallClockNow() - stamp) * 1e3);
                     });
                   }),
        tracks(participant,
               [&schedule, &o](const auto& m, const auto&) {
                 AtTrigger(schedule, o, FromMsgTime(m.header().stamp()), [&](int64_t frame, int64_t) {
                   o.tracker_T_field_rig[frame] = FromMsgPose(m.T_field_rig());
                   for (const auto& t : m.tracks()) {
                     const auto& c = t.base_covariance();
                     Eigen::Matrix2d cov;
                     cov << c[0], c[1], c[2], c[3];
                     o.tracks[t.id()] = {{t.base_field().x(), t.base_field().y()}, cov, frame};
                   }
                 });
               }),
        images(participant,
               [&schedule, &o](const auto& m, const auto&) {
                 AtTrigger(schedule, o, FromMsgTime(m.header().stamp()), [&](int64_t frame, int64_t k) {
                   // Every 10th image is enough for the picture (the rig moves ~30 mm per frame over a 1 m view).
                   if (k < o.last_image_trigger + 10) return;
                   o.last_image_trigger = k;
                   o.images.emplace_back(frame, cv::Mat(static_cast<int>(m.height()), static_cast<int>(m.width()),
                                                        CV_8UC1, const_cast<uint8_t*>(m.data().data()))
                                                    .clone());
                 });
               }),
        progress(participant,
                 [&o](const auto& m, const auto&) {
                   if (m.node() != "tracker_node") return;
                   std::lock_guard<std::mutex> lock(o.mutex);
                   o.tracker = dds::FromMsg(m);
                 }),
        diagnostics(participant, [&o](const auto& m, const auto&) {
          std::lock_guard<std::mutex> lock(o.mutex);
          for (const auto& s : m.status()) {
            o.node_messages[s.name()] = s.message();
            for (const auto& kv : s.values()) o.node_figures[s.name()][kv.key()] = kv.value();
            if (!o.first_figures.count(s.name())) o.first_figures[s.name()] = o.node_figures[s.name()];
          }
        }) {}

  static void OnTarget(const HarvestTarget& target, const SharedSchedule& schedule, Observed& o) {
    const TimeNs stamp = target.trigger_stamp_ns;
    AtTrigger(schedule, o, stamp, [&](int64_t frame, int64_t) {
      Target t;
      t.track_id = target.track_id;
      t.decision = static_cast<int>(target.decision);
      t.cut_point_rig = target.cut_point_rig;
      t.stem_length_m = target.stem_length_m;
      t.frame_index = frame;
      t.uncertain = target.uncertain;
      t.reachable = target.reachable;
      if (!o.target_keys.insert({t.track_id, stamp}).second) {
        ++o.targets_received_again;
        return;
      }
      o.targets.push_back(t);
      o.trigger_to_target_ms.Add(ToSeconds(WallClockNow() - stamp) * 1e3);
    });
  }

  dds::Reader<topics::HarvestTargets> targets;
  dds::Reader<topics::Hypotheses> hypotheses;
  dds::Reader<topics::Tracks> tracks;
  dds::Reader<topics::GroundImage> images;
  dds::Reader<topics::Progress> progress;
  dds::Reader<topics::Diagnostics> diagnostics;
};

// Whether the run is over (the caller holds o.mutex): in lockstep every instant stepped, every
// target in and the trigger source's last report; in realtime the last instant in (plus a
// moment for its decisions), or the data ended a while ago.
bool RunIsOver(const sim::TriggerSchedule& schedule, const Observed& o, TimeNs now_wall) {
  if (schedule.lockstep) {
    const bool source_done = Figure(o, "sim_serve", "triggers_fired") == std::to_string(schedule.triggers());
    return o.tracker.stamp_ns >= schedule.Stamp(schedule.triggers() - 1) && o.targets.size() >= o.tracker.outputs &&
           source_done;
  }
  const TimeNs end_of_data = schedule.first_stamp_ns + schedule.triggers() * schedule.period_ns;
  const bool all_in = o.last_trigger >= schedule.triggers() - 1;
  return (all_in && now_wall > end_of_data + FromSeconds(0.5)) || now_wall > end_of_data + FromSeconds(5);
}

void PrintProgress(const sim::TriggerSchedule& schedule, const Observed& o, TimeNs start) {
  int d[4] = {0, 0, 0, 0};
  for (const Target& t : o.targets) ++d[t.decision & 3];
  std::printf("  t = %4.1f s  instants %4llu / %lld  hypotheses %6llu  tracks %4zu  targets %3zu (harvest %d, "
              "discard %d, leave %d)\n",
              ToSeconds(MonotonicNow() - start), static_cast<unsigned long long>(o.instants),
              static_cast<long long>(schedule.triggers()), static_cast<unsigned long long>(o.hypotheses),
              o.tracks.size(), o.targets.size(), d[1], d[2], d[3]);
  std::fflush(stdout);
}

// Until the run is over, interrupted, or (lockstep) without a new instant at the tracker for the
// timeout: in lockstep a slow instant (a calibration solve on a loaded machine took 380 s) is no
// reason to stop, only a run that makes no progress. Prints progress each second.
void WaitForTheEnd(const Args& args, const sim::TriggerSchedule& schedule, Observed& o, TimeNs start) {
  TimeNs last_progress = 0;
  uint64_t last_inputs = 0;
  TimeNs deadline_from = start;
  while (!ShutdownRequested()) {
    WaitForShutdown(std::chrono::milliseconds(50));
    std::lock_guard<std::mutex> lock(o.mutex);
    if (RunIsOver(schedule, o, WallClockNow())) break;
    if (schedule.lockstep && o.tracker.inputs != last_inputs) {
      last_inputs = o.tracker.inputs;
      deadline_from = MonotonicNow();
    }
    if (MonotonicNow() > deadline_from + FromSeconds(args.timeout_s)) break;
    if (MonotonicNow() - last_progress > kNsPerSecond) {
      last_progress = MonotonicNow();
      PrintProgress(schedule, o, start);
    }
  }
}

// The run's targets against the truth (the caller holds o.mutex).
Evaluation EvaluateRun(const Args& args, const sim::Dataset& dataset, const sim::TriggerSchedule& schedule,
                       const Observed& o) {
  const Options options = RunOptions(dataset.rig);
  // Trigger 0 waits for every camera (sim_serve --start-together), so the run counts from its first instant.
  const int64_t first_frame = FrameOf(schedule, o.first_trigger);
  const int64_t last_frame = schedule.frame_indices[static_cast<size_t>(std::min(o.last_trigger, schedule.triggers() - 1))];
  Evaluation result = Evaluate(dataset.truth, o.targets, options, first_frame, last_frame);
  // In lockstep every instant reaches the tracker; the monitor's own reader of the best-effort
  // hypotheses may have missed the first ones.
  result.set_instants(static_cast<int32_t>(schedule.lockstep ? o.tracker.inputs : o.instants));
  result.set_triggers(static_cast<int32_t>(schedule.triggers()));
  result.set_pacing(schedule.lockstep ? "lockstep" : "realtime");
  result.set_dataset(args.dataset);
  if (schedule.lockstep) result.set_lockstep_stalls(std::atoi(Figure(o, "sim_serve", "lockstep_stalls").c_str()));
  return result;
}

// One node's line of the summary: its status and the figures of its diagnostics that matter.
std::string NodeLine(const Observed& o, const std::string& name, bool lockstep) {
  std::ostringstream s;
  s << "  " << name << " [" << o.node_messages.at(name) << "]";
  if (name.rfind("camera_node", 0) == 0) {
    // In lockstep the stamps are the dataset's, so rates and latencies against the wall clock mean nothing.
    if (!lockstep) s << ": " << Figure(o, name, "frame_rate_hz") << " Hz,";
    s << " tiles " << Figure(o, name, "tiles_published") << ", dropped " << Figure(o, name, "frames_dropped")
      << ", incomplete " << Figure(o, name, "incomplete_buffers") << ", late " << Figure(o, name, "frames_late")
      << ", process p50 " << Figure(o, name, "process_ms_p50") << " ms / p99 " << Figure(o, name, "process_ms_p99") << " ms";
    if (!lockstep) s << ", trigger->tile p50 " << Figure(o, name, "trigger_to_tile_ms_p50") << " ms";
    s << ", calibration v" << Figure(o, name, "calibration_version") << CpuPer(o, name, "tiles_published", "tile");
  } else if (name == "fusion_node") {
    s << ": instants " << Figure(o, name, "instants") << " (degraded " << Figure(o, name, "instants_degraded")
      << "), tiles dropped " << Figure(o, name, "tiles_dropped") << " (late " << Figure(o, name, "tiles_late") << ")";
    if (!lockstep) s << ", wait " << Figure(o, name, "sync_wait_ms") << " ms";
    s << ", fuse p50 " << Figure(o, name, "fuse_ms_p50") << " ms / p99 " << Figure(o, name, "fuse_ms_p99") << " ms"
      << CpuPer(o, name, "instants", "instant");
  } else if (name == "tracker_node") {
    s << ": steps " << Figure(o, name, "steps") << " (" << Figure(o, name, "steps_with_image")
      << " with image), targets " << Figure(o, name, "targets") << ", step p50 " << Figure(o, name, "step_ms_p50")
      << " ms / p99 " << Figure(o, name, "step_ms_p99") << " ms; motion from flow " << Figure(o, name, "motion_from_flow")
      << ", odometry " << Figure(o, name, "motion_from_odometry") << " (rejected " << Figure(o, name, "odometry_rejected") << "), predicted " << Figure(o, name, "motion_predicted")
      << "; flow failed " << Figure(o, name, "flow_failed") << ", inliers p50 " << Figure(o, name, "flow_inliers_p50")
      << " of " << Figure(o, name, "flow_patches_p50") << " patches, sigma p50 " << Figure(o, name, "flow_sigma_mm_p50")
      << " mm, flow - odometry p50 " << Figure(o, name, "flow_minus_odometry_mm_p50") << " mm"
      << "; checkpoint write (its own thread) p50 " << Figure(o, name, "checkpoint_write_ms_p50") << " ms / p99 "
      << Figure(o, name, "checkpoint_write_ms_p99") << " ms, superseded before written "
      << Figure(o, name, "checkpoint_writes_replaced") << ", restored " << Figure(o, name, "checkpoint_restored")
      << ", inputs replayed " << Figure(o, name, "inputs_replayed") << ", targets sent again "
      << Figure(o, name, "targets_republished") << " (received again, dropped: " << o.targets_received_again << ")"
      << CpuPer(o, name, "steps", "step");
  } else {
    for (const auto& [k, v] : o.node_figures.at(name)) s << " " << k << "=" << v;
    if (name == "sim_serve") s << CpuPer(o, name, "triggers_fired", "trigger");
  }
  s << "\n";
  return s.str();
}

// The summary's lines on the bed and the pacing.
std::string RunHeader(const Args& args, const sim::Dataset& dataset, const Observed& o, const Evaluation& result,
                      bool lockstep) {
  std::ostringstream s;
  char line[512];
  s << "\n=== asparagus-perception: run summary ===\n";
  std::snprintf(line, sizeof line,
                "Bed: %s (preset %s, seed %llu), %d cameras, %lld frames processed of %lld (all cameras from frame "
                "%lld)\n",
                args.dataset.c_str(), dataset.truth.preset().c_str(),
                static_cast<unsigned long long>(dataset.truth.seed()), dataset.rig.camera_size(),
                static_cast<long long>(result.instants()), static_cast<long long>(result.triggers()),
                static_cast<long long>(o.first_full_trigger));
  s << line;
  if (lockstep) {
    std::snprintf(line, sizeof line,
                  "Pacing: lockstep (each trigger fired once every process had finished the one before; %lld "
                  "stall(s))\n",
                  static_cast<long long>(result.lockstep_stalls()));
    s << line;
    // A stalled trigger fired before every process had finished: the figures below depend on
    // this machine's load and are not comparable with another run's.
    if (result.lockstep_stalls() > 0) {
      std::snprintf(line, sizeof line, "WARNING: not reproducible (stalls)\n");
    } else if (result.instants() < result.triggers()) {
      std::snprintf(line, sizeof line, "WARNING: incomplete: %d of %d instants (no progress for %.0f s)\n",
                    result.instants(), result.triggers(), args.timeout_s);
    } else {
      line[0] = '\0';
    }
  } else {
    std::snprintf(line, sizeof line, "Pacing: realtime (the cameras triggered on the wall clock)\n");
  }
  s << line;
  return s.str();
}

// summary.txt: the bed and pacing, the decisions, the latencies (realtime), each node's line.
std::string Summary(const Args& args, const sim::Dataset& dataset, const Observed& o, const Evaluation& result,
                    bool lockstep) {
  std::ostringstream s;
  char line[512];
  s << RunHeader(args, dataset, o, result, lockstep);
  std::snprintf(line, sizeof line, "Spears that crossed the view: %d standing, %d lying spears and weeds\n",
                result.expected_standing(), result.expected_never());
  s << line << "\nDecisions against the truth (spears that crossed the whole view):\n" << Table(result);
  if (lockstep) {
    std::snprintf(line, sizeof line, "\nLatency: not measured in lockstep pacing (the stamps are the dataset's)\n");
  } else {
    std::snprintf(line, sizeof line,
                  "\nLatency from the camera trigger (wall clock, this machine):\n"
                  "  to hypotheses on the wire: p50 %.1f ms, p99 %.1f ms, max %.1f ms\n"
                  "  to harvest targets:        p50 %.1f ms, p99 %.1f ms, max %.1f ms (from the trigger of the deciding "
                  "frame)\n",
                  o.trigger_to_hypotheses_ms.Quantile(0.5), o.trigger_to_hypotheses_ms.Quantile(0.99),
                  o.trigger_to_hypotheses_ms.Max(), o.trigger_to_target_ms.Quantile(0.5),
                  o.trigger_to_target_ms.Quantile(0.99), o.trigger_to_target_ms.Max());
  }
  s << line;
  if (!lockstep) s << StageBudget(o);
  s << "\nNodes:\n";
  for (const auto& [name, figures] : o.node_figures) s << NodeLine(o, name, lockstep);
  return s.str();
}

int Run(const Args& args) {
  const sim::Dataset dataset = sim::ReadDataset(args.dataset);
  if (dataset.truth.object_size() == 0) throw std::runtime_error(args.dataset + ": the dataset has no ground truth");
  dds::LoadProfiles(args.profiles);
  dds::Participant participant(args.domain, "monitor");
  Observed o;
  SharedSchedule schedule;
  const Subscriptions readers(participant, dataset.rig, schedule, o);
  if (args.lockstep) schedule.Set(LockstepSchedule(dataset));
  if (args.lockstep &&
      !dds::WaitUntilMatched(
          [&] {
            return readers.targets.MatchedWriters() >= 1 && readers.hypotheses.MatchedWriters() >= 1 &&
                   readers.tracks.MatchedWriters() >= 1;
          },
          kComponent, "the tracker's and fusion's writers (lockstep)")) {
    return 130;
  }
  dds::ProgressPublisher monitor_progress(participant, "monitor");
  monitor_progress.Publish(NodeProgress{});

  const TimeNs start = MonotonicNow();
  const TimeNs deadline = start + FromSeconds(args.timeout_s);
  LogInfo(kComponent, "waiting for the cameras to start (", args.stamps, ")");
  while (!schedule.Known()) {
    if (ShutdownRequested()) return 130;
    if (MonotonicNow() > deadline) throw std::runtime_error("no camera started within the timeout");
    if (auto s = sim::ReadTriggerSchedule(args.stamps)) schedule.Set(*s);
    WaitForShutdown(std::chrono::milliseconds(20));
  }
  const sim::TriggerSchedule& run = schedule.Get();
  const double duration_s = ToSeconds(run.triggers() * run.period_ns);
  std::printf("Running the pipeline over %lld frames (%.1f s of bed at %.0f Hz)\n",
              static_cast<long long>(run.triggers()), duration_s, 1e9 / run.period_ns);
  std::fflush(stdout);
  WaitForTheEnd(args, run, o, start);

  std::lock_guard<std::mutex> lock(o.mutex);
  if (o.instants == 0 && ShutdownRequested()) {
    std::printf("Interrupted before the first hypotheses.\n");
    return 130;
  }
  if (o.instants == 0) throw std::runtime_error("no hypotheses were received: the pipeline did not run");
  const Evaluation result = EvaluateRun(args, dataset, run, o);
  const std::string summary = Summary(args, dataset, o, result, run.lockstep);
  std::filesystem::create_directories(args.out);
  std::printf("%s", summary.c_str());
  std::ofstream(args.out + "/summary.txt") << summary;
  std::ofstream(args.out + "/evaluation.json") << ToJson(result) << "\n";
  WriteTargets(args.out + "/targets.csv", o.targets);
  DrawBed(dataset, run, o, args.out + "/bed.png");
  std::printf("\nWrote %s/summary.txt, evaluation.json, targets.csv and bed.png\n", args.out.c_str());
  return 0;
}

}  // namespace
}  // namespace asparagus::eval

int main(int argc, char** argv) {
  using namespace asparagus::eval;
  return asparagus::RunCommand("monitor", argc, argv, kSpec, kUsage, ParseArgs, Run);
}
