// A main loop's sleep until its next deadline that a producer can cut short: the loop sleeps under
// the mutex it shares with the producers (DDS callbacks), and a producer that brings the next
// deadline forward wakes it. Instead of polling every millisecond (issue 36: a 1 ms poll cost CPU at
// every wake-up). A signal handler cannot wake it (it may not touch a condition variable), so the
// caller caps the deadline by how often it looks at its shutdown flag.
#pragma once

#include <condition_variable>
#include <mutex>
#include <optional>

#include "common/time.h"

namespace asparagus {

class DeadlineSleep {
 public:
  // With `lock` holding the mutex that every WakeIfSooner is called under: sleeps until
  // `deadline_ns` (MonotonicNow) or until a WakeIfSooner with an earlier due, whichever comes first,
  // and returns true when woken (at once: the caller takes its new deadline). A deadline already
  // past returns false at once. Throws std::logic_error when `lock` does not hold its mutex.
  bool Until(std::unique_lock<std::mutex>& lock, TimeNs deadline_ns);

  // Under the sleeper's mutex: wakes the sleeper when `due_ns` (MonotonicNow; nullopt: nothing due)
  // is before the deadline it sleeps to. Returns whether it woke it: false when nothing sleeps or
  // the sleeper is due first anyway.
  bool WakeIfSooner(std::optional<TimeNs> due_ns);

 private:
  std::condition_variable wake_;
  std::optional<TimeNs> sleeping_until_;  // while a thread sleeps in Until
  bool woken_ = false;
};

}  // namespace asparagus
