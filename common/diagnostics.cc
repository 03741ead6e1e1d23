#include "common/diagnostics.h"

#include <algorithm>
#include <cstdio>

#include "common/log.h"
#include "common/msg_conversions.h"

namespace asparagus::dds {

DiagnosticValues& DiagnosticValues::Add(const std::string& key, const std::string& value) {
  values_.emplace_back(key, value);
  return *this;
}

DiagnosticValues& DiagnosticValues::Add(const std::string& key, double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return Add(key, std::string(text));
}

DiagnosticValues& DiagnosticValues::Add(const std::string& key, int64_t value) {
  return Add(key, std::to_string(value));
}

DiagnosticValues& DiagnosticValues::Add(const std::string& key, uint64_t value) {
  return Add(key, std::to_string(value));
}

DiagnosticValues& DiagnosticValues::Add(const std::string& key, const RecentPercentiles& samples) {
  return Add(key + "_p50", samples.Quantile(0.5)).Add(key + "_p99", samples.Quantile(0.99)).Add(key + "_max", samples.Max());
}

DiagnosticsPublisher::DiagnosticsPublisher(Participant& participant, std::string name, std::string hardware_id)
    : writer_(participant), name_(std::move(name)), hardware_id_(std::move(hardware_id)) {}

void DiagnosticsPublisher::Publish(TimeNs stamp, Health level, const std::string& message,
                                   const DiagnosticValues& values) {
  const TimeNs now = MonotonicNow();
  if (const TimeNs jump = clock_.Observe(stamp, now); jump != 0) {
    LogWarn("diagnostics", name_, ": the wall clock jumped by ", ToSeconds(jump),
            " s; latencies measured against it around now are wrong (stamps come from the trigger)");
  }
  std::string text = message;
  if (clock_.jumps() > 0 && now - clock_.last_jump_at_ns() < kJumpWarningNs) {
    char jump[96];
    std::snprintf(jump, sizeof jump, "; the wall clock jumped by %+.3f s", ToSeconds(clock_.last_jump_ns()));
    text += jump;
    level = std::max(level, Health::kWarn);
  }
  diagnostic_msgs::msg::DiagnosticArray array;
  array.header().stamp(ToMsgTime(stamp));
  diagnostic_msgs::msg::DiagnosticStatus status;
  status.level(static_cast<uint8_t>(level));
  status.name(name_);
  status.message(text);
  status.hardware_id(hardware_id_);
  DiagnosticValues all = values;
  all.Add("wall_clock_jumps", clock_.jumps()).Add("wall_clock_last_jump_s", ToSeconds(clock_.last_jump_ns()));
  all.Add("cpu_s", ToSeconds(ProcessCpuNow()));
  for (const auto& [k, v] : all.values()) {
    diagnostic_msgs::msg::KeyValue kv;
    kv.key(k);
    kv.value(v);
    status.values().push_back(kv);
  }
  array.status().push_back(status);
  writer_.Write(array);
}

}  // namespace asparagus::dds
