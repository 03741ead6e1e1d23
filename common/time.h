// Time: signed 64-bit nanoseconds. Integers, not double, so that trigger stamps of one instant
// compare equal across cameras and 55 Hz periods add up without rounding.
#pragma once

#include <cstdint>

namespace asparagus {

using TimeNs = int64_t;

inline constexpr TimeNs kNsPerSecond = 1'000'000'000;

constexpr double ToSeconds(TimeNs t) { return static_cast<double>(t) * 1e-9; }
constexpr TimeNs FromSeconds(double s) { return static_cast<TimeNs>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

// Wall-clock time (CLOCK_REALTIME) for stamping at the edge of the system; libraries take time
// as an input and never call this.
TimeNs WallClockNow();
// Monotonic time for durations and deadlines.
TimeNs MonotonicNow();
// CPU time this process has used so far, user and system (CLOCK_PROCESS_CPUTIME_ID): what a
// process costs, to set beside its benchmark.
TimeNs ProcessCpuNow();

}  // namespace asparagus
