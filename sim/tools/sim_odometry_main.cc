// sim_odometry: the harvester's wheel odometry on the simulated bed. At every trigger of a running
// sim_serve (its --wall-clock-stamps schedule) it publishes the rig's true velocity, in the rig
// frame, with seeded noise, on rt/asparagus/odometry.
//
// sim_odometry --dataset DIR --stamps FILE --domain N --profiles A.xml,B.xml [--noise-m-s 0.01]
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "common/config.h"
#include "common/dds.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/topics.h"
#include "sim/dataset.h"
#include "sim/trigger_schedule.h"

namespace asparagus::sim {
namespace {

int Run(int argc, char** argv) {
  std::string dataset_dir, stamps;
  uint32_t domain = 0;
  std::vector<std::string> profiles;
  double noise = 0.01;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--dataset") dataset_dir = v;
    else if (k == "--stamps") stamps = v;
    else if (k == "--domain") domain = static_cast<uint32_t>(std::stoul(v));
    else if (k == "--noise-m-s") noise = std::stod(v);
    else if (k == "--profiles") {
      std::stringstream s(v);
      for (std::string f; std::getline(s, f, ',');) profiles.push_back(f);
    } else {
      throw ConfigError("sim_odometry: unknown option " + k + "\n");
    }
  }
  if (dataset_dir.empty() || stamps.empty() || profiles.empty()) {
    throw ConfigError("usage: sim_odometry --dataset DIR --stamps FILE --domain N --profiles A.xml,B.xml\n");
  }
  const Dataset dataset = ReadDataset(dataset_dir);
  std::map<int64_t, Pose3> pose;
  for (const DatasetRow& r : dataset.rows) pose[r.frame_index] = r.T_field_rig;
  dds::LoadProfiles(profiles);
  dds::Participant participant(domain, "sim_odometry");
  dds::Writer<topics::Odometry> writer(participant);

  std::optional<TriggerSchedule> schedule;
  while (!schedule && !ShutdownRequested()) {
    schedule = ReadTriggerSchedule(stamps);
    if (!schedule) WaitForShutdown(std::chrono::milliseconds(20));
  }
  if (!schedule) return 0;  // stopped before the cameras started
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0, noise);
  const double dt = ToSeconds(schedule->period_ns);
  for (int64_t k = std::max<int64_t>(0, (WallClockNow() - schedule->first_stamp_ns) / schedule->period_ns); !ShutdownRequested(); ++k) {
    const TimeNs stamp = schedule->first_stamp_ns + k * schedule->period_ns;
    // Paced to the trigger: odometry is a real-time sensor.
    const TimeNs wait = stamp - WallClockNow();
    if (wait > 0 && WaitForShutdown(std::chrono::nanoseconds(wait))) break;
    const int64_t t = k % schedule->triggers();
    const int64_t a = schedule->frame_indices[static_cast<size_t>(t == schedule->triggers() - 1 ? t - 1 : t)];
    const int64_t b = schedule->frame_indices[static_cast<size_t>(t == schedule->triggers() - 1 ? t : t + 1)];
    if (!pose.count(a) || !pose.count(b)) continue;
    const Pose3 delta = pose[a].inverse() * pose[b];  // motion in the rig frame of frame a
    const Eigen::Vector3d v = delta.translation() / (dt * static_cast<double>(b - a));
    const double yaw_rate = std::atan2(delta.linear()(1, 0), delta.linear()(0, 0)) / (dt * static_cast<double>(b - a));
    geometry_msgs::msg::TwistWithCovarianceStamped m;
    m.header().stamp(ToMsgTime(stamp));
    m.header().frame_id("rig");
    m.twist().twist().linear().x(v.x() + gauss(rng));
    m.twist().twist().linear().y(v.y() + gauss(rng));
    m.twist().twist().angular().z(yaw_rate);
    m.twist().covariance()[0] = noise * noise;
    m.twist().covariance()[7] = noise * noise;
    m.twist().covariance()[14] = noise * noise;
    m.twist().covariance()[35] = 1e-4;
    writer.Write(m);
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::sim

int main(int argc, char** argv) {
  return asparagus::RunMain("sim_odometry", [&]() -> int { return asparagus::sim::Run(argc, argv); });
}
