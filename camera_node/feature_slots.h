// Which frames camera_node extracts calibration features from (pure: stamps and the worker's
// state are arguments).
#pragma once

#include <cstdint>

#include "common/time.h"

namespace asparagus::camera {

// calib_node groups the cameras' features by exact trigger stamp, so every camera of the rig must
// pick the same trigger instants: the first trigger of each slot of the trigger clock (slot k is
// [k P, (k + 1) P) with P = 1 / features_rate_hz). A camera that cannot take that frame (its
// feature worker still busy, or the frame dropped) skips the slot: a later frame of the slot would
// be an instant that no other camera sends, and the instant would arrive short of a camera.
class FeatureSlots {
 public:
  // Both rates in Hz, finite and > 0 (`trigger_rate_hz`: the rig's common trigger); throws
  // std::invalid_argument naming the bad rate.
  FeatureSlots(double features_rate_hz, double trigger_rate_hz);

  // Called for every frame, in trigger order (trigger_stamp_ns of the common trigger clock);
  // `worker_idle`: the feature worker can take a frame now. True when this frame's features are
  // to be extracted: it is the first trigger of a slot not yet seen and the worker is idle.
  bool Take(TimeNs trigger_stamp_ns, bool worker_idle);

  // Slots whose first frame seen was not theirs to take (worker busy, or their first trigger
  // missed); a slot without any frame is not counted.
  uint64_t skipped() const { return skipped_; }

 private:
  TimeNs period_ns_;
  TimeNs trigger_period_ns_;
  bool seen_any_ = false;
  int64_t last_slot_ = 0;
  uint64_t skipped_ = 0;
};

}  // namespace asparagus::camera
