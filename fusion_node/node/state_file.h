// fusion_node's state file (config state_file): the RunState bytes, replaced whole by a rename,
// so that a kill leaves the old file or the new one.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fusion_node/run_state.h"

namespace asparagus::fusion {

struct LoadedState {
  std::optional<RunState> state;  // none: no file, or one refused
  std::string problem;            // why one was refused (it is set aside as FILE.bad); empty otherwise
};

// The state in `path` for the rig's `camera_ids`; refused when it does not parse, is of another
// rig or was written more than `max_age_s` ago (of another run).
LoadedState LoadState(const std::string& path, const std::vector<std::string>& camera_ids, double max_age_s);
// Replaces `path` with `bytes` (common/state_file.h ReplaceFile, not flushed to the disk); the
// problem, or empty.
std::string WriteState(const std::string& path, const std::string& bytes);

}  // namespace asparagus::fusion
