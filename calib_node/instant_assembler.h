// Groups the cameras' features of one trigger instant for the calibrator (pure: the caller's
// clock is an argument).
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "common/features.h"
#include "common/time.h"

namespace asparagus::calib {

// Groups the cameras' features by trigger stamp. An instant is complete when every rig camera
// sent; one still missing cameras wait_ns_ after its first features is released as it is.
// Instants leave in stamp order; features of an instant older than the last released one are late.
class InstantAssembler {
 public:
  enum class Added { kAccepted, kLate, kDuplicate };

  // `wait_ns`: how long an instant waits for the rest of the rig; `max_pending`: instants held at
  // once (the oldest goes first beyond it).
  InstantAssembler(size_t num_cameras, TimeNs wait_ns, size_t max_pending)
      : num_cameras_(num_cameras), wait_ns_(wait_ns), max_pending_(max_pending) {}

  Added Add(CameraFeatures f, TimeNs now, std::vector<InstantFeatures>* ready) {
    if (released_any_ && f.stamp_ns <= last_released_) return Added::kLate;
    auto [it, fresh] = pending_.try_emplace(f.stamp_ns);
    if (fresh) {
      it->second.first_seen = now;
      it->second.instant.stamp_ns = f.stamp_ns;
    }
    for (const CameraFeatures& c : it->second.instant.cameras) {
      if (c.camera_id == f.camera_id) return Added::kDuplicate;
    }
    it->second.instant.cameras.push_back(std::move(f));
    if (it->second.instant.cameras.size() == num_cameras_) {
      // Each camera's features arrive in stamp order (one reliable writer each), so once every
      // camera has sent this instant no older one can still complete.
      ReleaseUpTo(it->first, ready);
    }
    while (pending_.size() > max_pending_) Release(pending_.begin(), ready);
    return Added::kAccepted;
  }

  // Releases the instants whose wait ran out.
  void Poll(TimeNs now, std::vector<InstantFeatures>* ready) {
    TimeNs last_due = 0;
    bool due = false;
    for (const auto& [stamp, p] : pending_) {
      if (now - p.first_seen >= wait_ns_) {
        last_due = stamp;
        due = true;
      }
    }
    if (due) ReleaseUpTo(last_due, ready);
  }

  uint64_t complete() const { return complete_; }
  uint64_t incomplete() const { return incomplete_; }

 private:
  struct Pending {
    InstantFeatures instant;
    TimeNs first_seen = 0;
  };

  void ReleaseUpTo(TimeNs stamp, std::vector<InstantFeatures>* ready) {
    while (!pending_.empty() && pending_.begin()->first <= stamp) Release(pending_.begin(), ready);
  }
  void Release(std::map<TimeNs, Pending>::iterator it, std::vector<InstantFeatures>* ready) {
    (it->second.instant.cameras.size() == num_cameras_ ? complete_ : incomplete_) += 1;
    last_released_ = it->first;
    released_any_ = true;
    ready->push_back(std::move(it->second.instant));
    pending_.erase(it);
  }

  size_t num_cameras_;
  TimeNs wait_ns_;
  size_t max_pending_;
  std::map<TimeNs, Pending> pending_;
  TimeNs last_released_ = 0;
  bool released_any_ = false;
  uint64_t complete_ = 0, incomplete_ = 0;
};

}  // namespace asparagus::calib
