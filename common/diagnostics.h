// Publishing a node's health on rt/diagnostics as one diagnostic_msgs/DiagnosticStatus per node.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/clock_jump.h"
#include "common/dds.h"
#include "common/stats.h"
#include "common/time.h"
#include "common/topics.h"

namespace asparagus::dds {

enum class Health : uint8_t { kOk = 0, kWarn = 1, kError = 2, kStale = 3 };

// Key/value figures of one report; numbers are written with enough digits to be read back.
class DiagnosticValues {
 public:
  DiagnosticValues& Add(const std::string& key, const std::string& value);
  DiagnosticValues& Add(const std::string& key, double value);
  DiagnosticValues& Add(const std::string& key, int64_t value);
  DiagnosticValues& Add(const std::string& key, uint64_t value);
  // key_p50, key_p99 and key_max of a window of samples.
  DiagnosticValues& Add(const std::string& key, const RecentPercentiles& samples);
  const std::vector<std::pair<std::string, std::string>>& values() const { return values_; }

 private:
  std::vector<std::pair<std::string, std::string>> values_;
};

class DiagnosticsPublisher {
 public:
  // `name` identifies the node ("camera_node/cam0"), `hardware_id` what it serves (a serial).
  DiagnosticsPublisher(Participant& participant, std::string name, std::string hardware_id);
  // `stamp` is the wall clock now. Every report carries `wall_clock_jumps` and
  // `wall_clock_last_jump_s` (ClockJumpDetector between reports; for kJumpWarningNs after a jump
  // the report is at least a warning that names it) and ends with `cpu_s`, the process's CPU
  // time so far (ProcessCpuNow), so that the monitor can set each process's CPU per instant
  // beside its benchmark.
  void Publish(TimeNs stamp, Health level, const std::string& message, const DiagnosticValues& values);

  static constexpr TimeNs kJumpWarningNs = 10 * kNsPerSecond;

 private:
  ClockJumpDetector clock_;
  Writer<topics::Diagnostics> writer_;
  std::string name_;
  std::string hardware_id_;
};

}  // namespace asparagus::dds
