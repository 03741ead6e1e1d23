// calib_node's state file: the last good calibration across restarts (calibration.proto's text).
// The executable's files, kept apart from the library.
#pragma once

#include <optional>
#include <string>

#include "calib_node/calibration.h"
#include "common/config/rig.pb.h"

namespace asparagus::calib {

// The persisted calibration, if the file holds a usable one; *problem says why a present file was
// not used (never fatal: the node then starts from the nominal calibration).
std::optional<Calibration> LoadState(const std::string& path, const config::Rig& rig, std::string* problem);

// Writes to a temporary file in the same folder, flushes it to the disk and renames it over the
// old one: a power cut (usual on a harvester) leaves the old or the new calibration, never half of
// one. Returns the problem (naming the file and the system's reason: a full disk, a read-only
// folder), or empty; on a problem the old file is untouched and the temporary one removed.
std::string Persist(const std::string& path, const Calibration& calibration);

}  // namespace asparagus::calib
