#include "common/clock_jump.h"

namespace asparagus {

TimeNs ClockJumpDetector::Observe(TimeNs wall_ns, TimeNs monotonic_ns) {
  const TimeNs offset = wall_ns - monotonic_ns;
  const TimeNs step = offset - previous_offset_ns_;
  const bool first = !have_previous_;
  have_previous_ = true;
  previous_offset_ns_ = offset;
  if (first || (step <= tolerance_ns_ && step >= -tolerance_ns_)) return 0;
  ++jumps_;
  last_jump_ns_ = step;
  last_jump_at_ns_ = monotonic_ns;
  return step;
}

}  // namespace asparagus
