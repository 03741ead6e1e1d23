// tracker_node's checkpoint file: the tracker's whole state after its last step
// (tracker_checkpoint.proto's NodeCheckpoint), so that a node killed mid-run goes on where it
// stopped. The executable's files, kept apart from the library.
//
// Layout: the 8 bytes "ASPTRCK1", the payload's size (uint64, little-endian), the payload (binary
// Protobuf). A file cut short or of another kind is told apart from a valid one.
#pragma once

#include <optional>
#include <string>

#include "common/harvest_target.h"
#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {

inline constexpr uint32_t kCheckpointFormat = 1;

// The checkpoint in `path`; none when there is no file. *problem names the file and why a present
// one is unusable (unreadable, not a checkpoint, truncated, another format).
std::optional<proto::NodeCheckpoint> ReadCheckpoint(const std::string& path, std::string* problem);

// Writes a temporary file in the same folder and renames it over `path`: a process killed at any
// moment leaves the old or the new checkpoint, never half of one. Not flushed to the disk (at 55
// Hz an fsync would cost more than the step): a power cut may lose the last steps or leave a file
// that ReadCheckpoint refuses. `buffer` is reused between calls. Returns the problem (naming the
// file and the system's reason), or empty; on a problem the old file is untouched.
std::string WriteCheckpoint(const std::string& path, const proto::NodeCheckpoint& checkpoint, std::string* buffer);

// Moves an unusable checkpoint aside to `path`.bad (replacing an older one), so that it is kept for
// a look and not overwritten by the next step. Returns the problem, or empty.
std::string SetAside(const std::string& path);

// A target as the checkpoint keeps it, bit-exact, and back.
proto::HarvestTarget ToProto(const HarvestTarget& target);
HarvestTarget FromProto(const proto::HarvestTarget& target);

}  // namespace asparagus::tracker
