#include "camera_node/feature_slots.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace asparagus::camera {

namespace {

void CheckRate(double hz, const char* name) {
  if (!std::isfinite(hz) || hz <= 0) {
    throw std::invalid_argument(std::string("FeatureSlots: ") + name + " must be finite and > 0, got " +
                                std::to_string(hz));
  }
}

// Floor division: slot and offset stay right for stamps before the clock's epoch.
int64_t FloorDiv(TimeNs a, TimeNs b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0); }

}  // namespace

FeatureSlots::FeatureSlots(double features_rate_hz, double trigger_rate_hz) {
  CheckRate(features_rate_hz, "features_rate_hz");
  CheckRate(trigger_rate_hz, "trigger_rate_hz");
  period_ns_ = FromSeconds(1 / features_rate_hz);
  trigger_period_ns_ = FromSeconds(1 / trigger_rate_hz);
  if (period_ns_ <= 0 || trigger_period_ns_ <= 0) {
    throw std::invalid_argument("FeatureSlots: rates above 1 GHz (features " + std::to_string(features_rate_hz) +
                                " Hz, trigger " + std::to_string(trigger_rate_hz) + " Hz)");
  }
}

bool FeatureSlots::Take(TimeNs trigger_stamp_ns, bool worker_idle) {
  const int64_t slot = FloorDiv(trigger_stamp_ns, period_ns_);
  if (seen_any_ && slot <= last_slot_) return false;
  seen_any_ = true;
  last_slot_ = slot;
  // Exactly one trigger of a regular clock falls within one trigger period of the slot's start:
  // the slot's first, whichever camera looks. A trigger clock a little slower than trigger_rate_hz
  // (sim_serve's period is rounded to the microsecond: 182 ns long at 55 Hz) now and then leaves a
  // slot's first trigger just past that window, and every camera skips that slot alike.
  const bool first_of_slot = trigger_stamp_ns - slot * period_ns_ < trigger_period_ns_;
  if (first_of_slot && worker_idle) return true;
  ++skipped_;
  return false;
}

}  // namespace asparagus::camera
