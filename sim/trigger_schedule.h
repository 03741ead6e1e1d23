// The trigger schedule of a served dataset: sim_serve --wall-clock-stamps writes it once the first
// frame is out, so that other processes (the monitor, sim_odometry) can map a wall-clock trigger
// stamp back to the dataset frame it shows.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus::sim {

struct TriggerSchedule {
  TimeNs first_stamp_ns = 0;  // stamp of trigger 0 (wall clock in realtime pacing)
  TimeNs period_ns = 0;
  std::vector<int64_t> frame_indices;  // dataset frame of trigger k is frame_indices[k % size]
  // Lockstep pacing: trigger k is stamped stamps[k], the dataset's own stamp (no laps).
  bool lockstep = false;
  std::vector<TimeNs> stamps;

  int64_t triggers() const { return static_cast<int64_t>(frame_indices.size()); }
  // The trigger nearest to `stamp` (may be negative or beyond the first lap).
  int64_t Trigger(TimeNs stamp) const;
  TimeNs Stamp(int64_t trigger) const;
};

// Writes the schedule to `path` atomically (a temporary file renamed); throws std::runtime_error.
void WriteTriggerSchedule(const std::string& path, const TriggerSchedule& schedule);
// nullopt while the file does not exist; throws std::runtime_error naming the file when malformed.
std::optional<TriggerSchedule> ReadTriggerSchedule(const std::string& path);

}  // namespace asparagus::sim
