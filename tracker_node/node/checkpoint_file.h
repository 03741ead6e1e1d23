// tracker_node's checkpoint file: the tracker's whole state after its last step
// (tracker_checkpoint.proto's NodeCheckpoint), so that a node killed mid-run goes on where it
// stopped. The executable's files, kept apart from the library.
//
// Layout: the 8 bytes "ASPTRCK1", the payload's size (uint64, little-endian), the payload (binary
// Protobuf). A file cut short or of another kind is told apart from a valid one.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "common/harvest_target.h"
#include "common/stats.h"
#include "common/time.h"
#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {

class Tracker;

inline constexpr uint32_t kCheckpointFormat = 1;

// The checkpoint in `path`; none when there is no file. *problem names the file and why a present
// one is unusable (unreadable, not a checkpoint, truncated, another format).
std::optional<proto::NodeCheckpoint> ReadCheckpoint(const std::string& path, std::string* problem);

// Replaces `path` with the checkpoint (common/state_file.h ReplaceFile: a kill leaves the old or the
// new checkpoint). Not flushed to the disk (at 55 Hz an fsync would cost more than the step): a
// power cut may lose the last steps or leave a file that ReadCheckpoint refuses. `buffer` is
// reused between calls. Returns the problem (naming the file and the system's reason), or empty.
std::string WriteCheckpoint(const std::string& path, const proto::NodeCheckpoint& checkpoint, std::string* buffer);

// What a start made of the checkpoint file.
struct LoadedCheckpoint {
  std::optional<proto::NodeCheckpoint> checkpoint;  // restored into the tracker; none: it starts empty
  std::string problem;  // why a file that was there is not used (it is set aside), or empty
};

// Restores `tracker` (fresh) from the checkpoint in `path`, creating path's folder. A file that
// cannot be read, is older than `max_age_s` (of another run) or that the tracker refuses (other
// options, another rig) is set aside as `path`.bad, and the tracker then numbers its tracks from
// beyond any id an earlier life can have published (a thousand per millisecond of `wall_now`).
LoadedCheckpoint RestoreTracker(const std::string& path, double max_age_s, TimeNs wall_now, Tracker* tracker);

// Writes checkpoints to `path` on a thread of its own, so that a step does not wait for the disk
// (0.6-15 ms a write). A checkpoint submitted while the thread has not begun the one before
// replaces it: the file holds the newest, at most one write and `min_interval` behind. Writes begin
// at least `min_interval` apart: each copies the ~0.8 MB checkpoint into the page cache (0.05 s in
// place of every instant saved 0.26 ms of tracker_node's 3.9 ms CPU per instant at 55 Hz;
// tracker_node/README.md).
// Flush and destruction write the last one submitted at once.
class CheckpointWriter {
 public:
  explicit CheckpointWriter(std::string path, std::chrono::nanoseconds min_interval = std::chrono::nanoseconds(0));
  ~CheckpointWriter();
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;

  void Submit(proto::NodeCheckpoint checkpoint);
  // Blocks until everything submitted so far is written (or failed).
  void Flush();

  struct Stats {
    uint64_t written = 0, replaced = 0, failures = 0;
    std::string problem;  // the last write's, or empty
    RecentPercentiles write_ms{2048};
  };
  Stats stats() const;

 private:
  void Loop();

  const std::string path_;
  const std::chrono::nanoseconds min_interval_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<proto::NodeCheckpoint> pending_;
  bool writing_ = false, stop_ = false;
  int flushing_ = 0;  // callers in Flush: the next write does not wait for min_interval_
  Stats stats_;
  std::thread thread_;  // last: starts once the members above exist
};

// A target as the checkpoint keeps it, bit-exact, and back.
proto::HarvestTarget ToProto(const HarvestTarget& target);
HarvestTarget FromProto(const proto::HarvestTarget& target);

}  // namespace asparagus::tracker
