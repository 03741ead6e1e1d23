// What a fusion_node run keeps that changes its outputs, so that a node restarted after a kill
// goes on exactly where the killed one stopped (issue 34 item 2; fusion_node/README.md, "Crash
// survival"): the last instant published, the calibration versions accepted and the fused image's
// schedule. Pure: the executable keeps the bytes in a file.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus::fusion {

// The fused image goes out at most once per `period_ns`: an instant gets one when its stamp is at
// or past the due stamp, and the next is due 3/4 of a period later (an instant's jitter does not
// skip the next one). period_ns <= 0: never.
class ImageSchedule {
 public:
  explicit ImageSchedule(TimeNs period_ns) : period_ns_(period_ns) {}
  // Whether the instant stamped `stamp_ns`, which has a fused image when `has_image`, sends it;
  // when it does, the next one is scheduled.
  bool Take(TimeNs stamp_ns, bool has_image);
  TimeNs next_ns() const { return next_ns_; }
  void set_next_ns(TimeNs next_ns) { next_ns_ = next_ns; }

 private:
  TimeNs period_ns_;
  TimeNs next_ns_ = 0;
};

struct RunState {
  TimeNs published_through_ns = 0;  // the last instant whose hypotheses went out; 0: none
  uint64_t outputs = 0;             // hypotheses messages published
  uint32_t calibration_version = 0;  // the newest calibration held ready
  TimeNs next_image_stamp_ns = 0;    // ImageSchedule::next_ns
  std::map<std::string, std::set<uint32_t>> calibrations;  // versions accepted besides 0, by camera
};

// fusion_state.proto's bytes of `state` for the rig's `camera_ids`.
std::string SerializeRunState(const RunState& state, const std::vector<std::string>& camera_ids);
// The state in `bytes`; nullopt, with *problem naming why, when they do not parse, are of another
// rig (other camera ids) or name a camera the rig lacks.
std::optional<RunState> ParseRunState(const std::string& bytes, const std::vector<std::string>& camera_ids,
                                      std::string* problem);

}  // namespace asparagus::fusion
