#include "common/deadline_sleep.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace asparagus {

bool DeadlineSleep::Until(std::unique_lock<std::mutex>& lock, TimeNs deadline_ns) {
  if (!lock.owns_lock()) throw std::logic_error("DeadlineSleep::Until: the lock does not hold its mutex");
  sleeping_until_ = deadline_ns;
  woken_ = false;
  // MonotonicNow is steady_clock, the clock wait_for counts on. The predicate keeps a spurious
  // wake-up from ending the sleep early.
  const bool woken = wake_.wait_for(lock, std::chrono::nanoseconds(std::max<TimeNs>(0, deadline_ns - MonotonicNow())),
                                    [this] { return woken_; });
  sleeping_until_.reset();
  return woken;
}

bool DeadlineSleep::WakeIfSooner(std::optional<TimeNs> due_ns) {
  if (!sleeping_until_ || !due_ns || *due_ns >= *sleeping_until_) return false;
  woken_ = true;
  wake_.notify_one();
  return true;
}

}  // namespace asparagus
