// Internal to asparagus_calib (the Feeder's join): groups the cameras' features of one trigger
// instant for the calibrator, with the common StampJoiner (pure: the caller's clock is an argument).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/features.h"
#include "common/stamp_joiner.h"
#include "common/time.h"

namespace asparagus::calib {

// An instant is complete when every rig camera sent. REALTIME: one still missing cameras wait_ns
// after its first features goes on as it is; LOCKSTEP: it waits. Instants leave in stamp order,
// each listing its cameras in rig order; features of an instant older than one gone on are late.
class InstantAssembler {
 public:
  enum class Added { kAccepted, kLate, kDuplicate, kUnknownCamera };

  // `max_pending`: instants held at once (the oldest goes first beyond it).
  InstantAssembler(std::vector<std::string> camera_ids, config::Pacing pacing, TimeNs wait_ns, int max_pending)
      : joiner_(JoinOptions{std::move(camera_ids), pacing, wait_ns, max_pending}) {}

  Added Add(CameraFeatures f, TimeNs now, std::vector<InstantFeatures>* ready) {
    StampJoiner<CameraFeatures>::Ready joined;
    const TimeNs stamp = f.stamp_ns;
    const int camera = joiner_.SourceIndex(f.camera_id);
    const JoinAdded added = joiner_.Add(camera, stamp, std::move(f), now, &joined);
    Collect(std::move(joined), ready);
    switch (added) {
      case JoinAdded::kAccepted: return Added::kAccepted;
      case JoinAdded::kDuplicate: return Added::kDuplicate;
      case JoinAdded::kUnknownSource: return Added::kUnknownCamera;
      default: return Added::kLate;
    }
  }

  // Releases the instants whose wait ran out (REALTIME).
  void Poll(TimeNs now, std::vector<InstantFeatures>* ready) {
    StampJoiner<CameraFeatures>::Ready joined;
    joiner_.Poll(now, &joined);
    Collect(std::move(joined), ready);
  }

  uint64_t complete() const { return joiner_.complete(); }
  uint64_t incomplete() const { return joiner_.incomplete(); }

 private:
  static void Collect(StampJoiner<CameraFeatures>::Ready joined, std::vector<InstantFeatures>* ready) {
    for (Joined<CameraFeatures>& j : joined) {
      InstantFeatures instant;
      instant.stamp_ns = j.stamp_ns;
      for (auto& camera : j.parts) {
        if (camera) instant.cameras.push_back(std::move(*camera));
      }
      ready->push_back(std::move(instant));
    }
  }

  StampJoiner<CameraFeatures> joiner_;
};

}  // namespace asparagus::calib
