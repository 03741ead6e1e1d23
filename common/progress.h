// A process's progress through the trigger instants on rt/asparagus/progress (Progress.idl): what
// the trigger source waits for in lockstep pacing (deploy/README.md, "Pacing"), and what a monitor
// can show. Published in both pacings, so the traffic is the same.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "common/dds.h"
#include "common/lockstep.h"
#include "common/time.h"
#include "common/topics.h"

namespace asparagus::dds {

class ProgressPublisher {
 public:
  // `node`: the process's name, as in its diagnostics ("camera_node/cam0").
  ProgressPublisher(Participant& participant, std::string node);
  void Publish(const NodeProgress& state);
  // Writer::WaitForAcknowledgments: a process's last progress reaches its lockstep gate.
  bool WaitForAcknowledgments(int64_t timeout_ns) { return writer_.WaitForAcknowledgments(timeout_ns); }
  const std::string& node() const { return node_; }

 private:
  Writer<topics::Progress> writer_;
  std::string node_;
};

NodeProgress FromMsg(const asparagus_msgs::msg::Progress& msg);

// Blocks until `matched()` holds (a process's readers have found the writers of the inputs it
// needs), logging every few seconds that it waits for `what`. False when a shutdown came first.
bool WaitUntilMatched(const std::function<bool()>& matched, const std::string& component, const std::string& what);

}  // namespace asparagus::dds
