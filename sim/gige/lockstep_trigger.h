// The simulated rig's trigger generator in lockstep pacing (deploy/README.md, "Pacing"): over
// DDS it announces each trigger (rt/asparagus/triggers) and fires the served cameras only once
// every process has finished the previous one (common/lockstep.h, from rt/asparagus/progress).
// The executable's wiring of CameraServer to DDS; the decisions are LockstepGate's.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/gige/camera_server.h"

namespace asparagus::sim::gige {

struct LockstepTriggerOptions {
  uint32_t domain_id = 0;
  std::vector<std::string> profiles;  // Fast DDS XML files (qos.xml and a transport)
  // The rig's camera ids, in the server's camera order (camera node i is "camera_node/<id>").
  std::vector<std::string> camera_ids;
  bool calib_node = false;        // calib_node takes the cameras' features and publishes calibrations
  std::string odometry_node;      // publishes odometry up to each trigger (empty: none)
  std::vector<std::string> ready_nodes;  // need only be up before trigger 0 (the monitor)
  // A trigger still waiting for a process after this long is fired anyway (counted as a stall,
  // logged with what it waited for), so that a lost sample or a dead process cannot hang a run.
  double stall_timeout_s = 60;
};

struct LockstepTriggerReport {
  int64_t triggers = 0;  // fired
  int64_t stalls = 0;
};

// Fires every trigger of the server's frames and waits for them to finish, then reports it and waits
// for the shutdown (the monitor ends the run on that report). `on_first_trigger` is called once trigger 0 is about to fire (the schedule can then
// be written).
LockstepTriggerReport DriveLockstep(CameraServer& server, const FrameProvider& frames,
                                    const LockstepTriggerOptions& options,
                                    const std::function<void()>& on_first_trigger);

}  // namespace asparagus::sim::gige
