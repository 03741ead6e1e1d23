// Tells a step of the wall clock (an NTP step, a clock set by hand) from the monotonic clock's
// steady run. The system's stamps come from the trigger and its waits from the monotonic clock,
// so a step changes no output; it only falsifies the latencies measured against the wall clock
// around it, which is what a node's diagnostics then say. Pure: both clocks are inputs.
#pragma once

#include <cstdint>

#include "common/time.h"

namespace asparagus {

class ClockJumpDetector {
 public:
  // Steps up to `tolerance_ns` are drift and scheduling, not jumps.
  explicit ClockJumpDetector(TimeNs tolerance_ns = kNsPerSecond / 2) : tolerance_ns_(tolerance_ns) {}
  // One reading of both clocks: the wall clock's step since the previous reading beyond the
  // monotonic clock's (signed), or 0 within the tolerance and at the first reading.
  TimeNs Observe(TimeNs wall_ns, TimeNs monotonic_ns);
  uint64_t jumps() const { return jumps_; }
  TimeNs last_jump_ns() const { return last_jump_ns_; }
  // Monotonic time of the last jump; meaningful once jumps() > 0.
  TimeNs last_jump_at_ns() const { return last_jump_at_ns_; }

 private:
  TimeNs tolerance_ns_;
  bool have_previous_ = false;
  TimeNs previous_offset_ns_ = 0;  // wall - monotonic at the previous reading
  uint64_t jumps_ = 0;
  TimeNs last_jump_ns_ = 0, last_jump_at_ns_ = 0;
};

}  // namespace asparagus
