// sim_odometry: the harvester's wheel odometry on the simulated bed (sim/odometry.h) on
// rt/asparagus/odometry: the rig's true velocity at the encoder's own rate, late, with a scale
// error, a bias, noise and wheel-slip bursts, each an option. Realtime pacing: each sample is
// published when it arrives, on the trigger schedule of a running sim_serve (its
// --wall-clock-stamps file), lap after lap. Lockstep pacing: at each trigger sim_serve announces
// (rt/asparagus/triggers), the samples that have arrived by then, and then its progress
// (rt/asparagus/progress, "sim_odometry"), which tracker_node waits for. --help lists the options.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <tuple>
#include <map>
#include <mutex>
#include <sstream>

#include "common/command_line.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/topics.h"
#include "sim/dataset.h"
#include "sim/odometry.h"
#include "sim/trigger_schedule.h"

namespace asparagus::sim {
namespace {

constexpr const char* kUsage =
    "usage: sim_odometry --dataset DIR --stamps FILE --domain N --profiles A.xml,B.xml\n"
    "                    [--pace realtime|lockstep] [--rate-hz 50] [--latency-s 0.005:0.02]\n"
    "                    [--noise-m-s 0.01] [--scale-error 0] [--bias-m-s 0]\n"
    "                    [--slip-bursts-per-s 0] [--slip 0.05:0.2] [--slip-duration-s 0.2:1]\n"
    "                    [--seed 7]\n"
    "  --scale-error E: the encoder reads (1 + E) times the speed (a worn wheel: +-0.02).\n"
    "  Slip bursts come as a Poisson process; in each the wheels over-read by a fraction drawn\n"
    "  from --slip for a time drawn from --slip-duration-s.\n";

struct Args {
  std::string dataset, stamps;
  uint32_t domain = 0;
  std::vector<std::string> profiles;
  bool lockstep = false;
  OdometryModel model;
};

// "MIN:MAX" of `option`, or `fallback` when the option is absent.
std::pair<double, double> Range(const CommandLine& c, const std::string& option, std::pair<double, double> fallback) {
  if (!c.Has(option)) return fallback;
  const std::string text = c.Text(option);
  const size_t colon = text.find(':');
  if (colon == std::string::npos) throw UsageError(option + " needs MIN:MAX, got '" + text + "'");
  return {CommandLine::ParseNumber(option, text.substr(0, colon)), CommandLine::ParseNumber(option, text.substr(colon + 1))};
}

const CommandSpec kSpec{{"--dataset", "--stamps", "--domain", "--pace", "--rate-hz", "--latency-s", "--noise-m-s",
                         "--scale-error", "--bias-m-s", "--slip-bursts-per-s", "--slip", "--slip-duration-s", "--seed",
                         "--profiles"}};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.dataset = c.Required("--dataset");
  a.stamps = c.Required("--stamps");
  ParseDdsOptions(c, &a.profiles, &a.domain);
  const std::string pace = c.Text("--pace", "realtime");
  if (pace != "realtime" && pace != "lockstep") throw UsageError("--pace needs realtime or lockstep, got '" + pace + "'");
  a.lockstep = pace == "lockstep";
  OdometryModel& m = a.model;
  m.rate_hz = c.Number("--rate-hz", m.rate_hz);
  std::tie(m.latency_min_s, m.latency_max_s) = Range(c, "--latency-s", {m.latency_min_s, m.latency_max_s});
  m.noise_m_s = c.Number("--noise-m-s", m.noise_m_s);
  m.scale_error = c.Number("--scale-error", m.scale_error);
  m.bias_m_s = c.Number("--bias-m-s", m.bias_m_s);
  m.slip_bursts_per_s = c.Number("--slip-bursts-per-s", m.slip_bursts_per_s);
  std::tie(m.slip_min, m.slip_max) = Range(c, "--slip", {m.slip_min, m.slip_max});
  std::tie(m.slip_min_s, m.slip_max_s) = Range(c, "--slip-duration-s", {m.slip_min_s, m.slip_max_s});
  m.seed = static_cast<uint64_t>(c.Integer("--seed", static_cast<long>(m.seed), 0));
  if (const std::string p = m.Problems(); !p.empty()) throw UsageError(p);
  return a;
}

// What the encoder reports of sample `s`, stamped `stamp` (its own, or moved onto the served
// lap's timeline).
Odometry Reading(const OdometrySample& s, TimeNs stamp) {
  Odometry o;
  o.stamp_ns = stamp;
  o.velocity_rig_m_s = s.velocity_m_s;
  o.velocity_covariance_m2_s2 = Eigen::Matrix2d::Identity() * s.velocity_variance;
  o.yaw_rate_rad_s = s.yaw_rate_rad_s;
  o.yaw_rate_variance_rad2_s2 = 1e-4;  // a claimed 0.01 rad/s (the model adds no yaw error)
  return o;
}

// Lap after lap of the schedule, each sample at its arrival on the wall clock.
void PublishRealtime(const std::vector<OdometrySample>& samples, const TriggerSchedule& schedule, TimeNs dataset_t0,
                     dds::Writer<topics::Odometry>& writer) {
  const TimeNs lap = schedule.triggers() * schedule.period_ns;
  for (int64_t l = std::max<int64_t>(0, (WallClockNow() - schedule.first_stamp_ns) / lap); !ShutdownRequested(); ++l) {
    const TimeNs offset = schedule.first_stamp_ns + l * lap - dataset_t0;
    for (const OdometrySample& s : samples) {
      if (s.stamp_ns - dataset_t0 >= lap) break;  // beyond the triggers served
      const TimeNs wait = s.arrival_ns + offset - WallClockNow();
      if (wait < 0) continue;
      if (WaitForShutdown(std::chrono::nanoseconds(wait))) return;
      writer.Write(ToMsg(Reading(s, s.stamp_ns + offset)));
    }
  }
}

// At each announced trigger, what has arrived by then, then the progress.
void PublishLockstep(const std::vector<OdometrySample>& samples, dds::Participant& participant,
                     dds::Writer<topics::Odometry>& writer) {
  dds::ProgressPublisher progress(participant, "sim_odometry");
  std::mutex mutex;
  size_t next = 0;
  NodeProgress state;
  dds::Reader<topics::Triggers> triggers(participant, [&](const auto& msg, const auto&) {
    const TimeNs stamp = FromMsgTime(msg.header().stamp());
    std::lock_guard<std::mutex> lock(mutex);
    for (; next < samples.size() && samples[next].arrival_ns <= stamp; ++next) {
      writer.Write(ToMsg(Reading(samples[next], samples[next].stamp_ns)));
      ++state.outputs;
    }
    state.stamp_ns = std::max(state.stamp_ns, stamp);
    progress.Publish(state);
  });
  if (!dds::WaitUntilMatched([&] { return triggers.MatchedWriters() >= 1 && writer.MatchedReaders() >= 1; },
                             "sim_odometry", "the trigger source and the tracker's reader (lockstep)")) {
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    progress.Publish(state);
  }
  while (!WaitForShutdown(std::chrono::milliseconds(100))) {
  }
}

// The poses on the served timeline: `sim_serve --rate-hz` serves the frames at another rate than
// they were rendered at, so on the wall clock the rig moves that much slower (or faster), and so
// must its odometry. Without it, at half the rate the odometry said twice the speed the frames
// showed, for the first half of each lap only.
std::vector<std::pair<TimeNs, Pose3>> OnSchedule(std::vector<std::pair<TimeNs, Pose3>> poses,
                                                 const TriggerSchedule& schedule) {
  const TimeNs t0 = poses.front().first;
  const double rendered_period_ns = static_cast<double>(poses.back().first - t0) / static_cast<double>(poses.size() - 1);
  const double scale = static_cast<double>(schedule.period_ns) / rendered_period_ns;
  for (auto& [stamp, pose] : poses) stamp = t0 + std::llround(static_cast<double>(stamp - t0) * scale);
  return poses;
}

int Run(const Args& args) {
  const Dataset dataset = ReadDataset(args.dataset);
  std::vector<std::pair<TimeNs, Pose3>> poses;
  for (const DatasetRow& r : dataset.rows) poses.emplace_back(r.trigger_stamp_ns, r.T_field_rig);
  if (poses.size() < 2) throw std::runtime_error(args.dataset + ": odometry needs at least two frames");
  dds::LoadProfiles(args.profiles);
  dds::Participant participant(args.domain, "sim_odometry");
  dds::Writer<topics::Odometry> writer(participant);
  if (args.lockstep) {
    PublishLockstep(SimulateOdometry(poses, args.model), participant, writer);
    return 0;
  }
  std::optional<TriggerSchedule> schedule;
  while (!schedule && !ShutdownRequested()) {
    schedule = ReadTriggerSchedule(args.stamps);
    if (!schedule) WaitForShutdown(std::chrono::milliseconds(20));
  }
  if (schedule) {
    PublishRealtime(SimulateOdometry(OnSchedule(poses, *schedule), args.model), *schedule, poses.front().first, writer);
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::sim

int main(int argc, char** argv) {
  using namespace asparagus::sim;
  return asparagus::RunCommand("sim_odometry", argc, argv, kSpec, kUsage, ParseArgs, Run);
}
