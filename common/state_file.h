// The files a node keeps its state in across a restart (tracker_node's checkpoint, fusion_node's
// run state, calib_node's calibration): each is replaced whole, and one the node cannot use is
// set aside for a look rather than overwritten.
#pragma once

#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

namespace asparagus {

// Writes `parts`, in order, to PATH.tmp in the same folder and renames it onto `path`, so that a
// process killed at any moment leaves the old file or the new one, never half of one. `durable`:
// fsync before the rename, so that a power cut keeps the new file too (a disk flush: for rare
// writes). On a problem the old file is untouched and the temporary one removed (a full disk gets
// its space back). Returns the problem, naming the file and the system's reason, or empty.
std::string ReplaceFile(const std::string& path, std::initializer_list<std::string_view> parts, bool durable);

// Moves `path` to PATH.bad (replacing an older one). Returns the problem, or empty.
std::string SetAside(const std::string& path);

// Seconds since `path` was last written; none when that cannot be told.
std::optional<double> FileAgeSeconds(const std::string& path);

}  // namespace asparagus
