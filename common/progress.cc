#include "common/progress.h"

#include <chrono>

#include "common/log.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"

namespace asparagus::dds {

ProgressPublisher::ProgressPublisher(Participant& participant, std::string node)
    : writer_(participant), node_(std::move(node)) {}

void ProgressPublisher::Publish(const NodeProgress& state) {
  asparagus_msgs::msg::Progress m;
  m.header().stamp(ToMsgTime(state.stamp_ns));
  m.node(node_);
  m.calibration_version(state.calibration_version);
  m.inputs(state.inputs);
  m.outputs(state.outputs);
  writer_.Write(m);
}

NodeProgress FromMsg(const asparagus_msgs::msg::Progress& msg) {
  NodeProgress s;
  s.stamp_ns = FromMsgTime(msg.header().stamp());
  s.calibration_version = msg.calibration_version();
  s.inputs = msg.inputs();
  s.outputs = msg.outputs();
  return s;
}

bool WaitUntilMatched(const std::function<bool()>& matched, const std::string& component, const std::string& what) {
  TimeNs next_log = MonotonicNow() + 5 * kNsPerSecond;
  while (!matched()) {
    if (WaitForShutdown(std::chrono::milliseconds(10))) return false;
    if (MonotonicNow() >= next_log) {
      next_log += 5 * kNsPerSecond;
      LogInfo(component, "waiting for ", what);
    }
  }
  return true;
}

}  // namespace asparagus::dds
