// The replay's logic without DDS, files or clock: which topics a recording offers, and the order
// and moment each message goes out. When is a strategy object (Pacer): TimedPacer keeps the
// recorded timing at any rate; a lockstep pacer (wait for every node's progress) fits the same
// interface. recording/node/replay_main.cc publishes through common/raw_dds.h.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "recording/channel_info.h"
#include "recording/mcap.h"

namespace asparagus::recording {

// A message on its way out, from the `writer`-th writer of its topic (ChannelInfo::writer).
struct ReplayMessage {
  const std::string& topic;
  int writer;
  const mcap::Message& message;
};

// Decides when each message of a replay is published.
class Pacer {
 public:
  virtual ~Pacer() = default;
  // A pass over the recording starts at log time `start_log_time_ns` (the start offset applied).
  virtual void Start(int64_t start_log_time_ns) = 0;
  // Blocks until `m` is due; false when the replay must stop.
  virtual bool WaitFor(const ReplayMessage& m) = 0;
  // After `m` was published.
  virtual void Published(const ReplayMessage& m) { (void)m; }
  // Asked before WaitFor: true when `m` is not to be published at all.
  virtual bool Skips(const ReplayMessage& m) { (void)m; return false; }
  // After the last message of a pass; blocks until the pass is done, false when the replay must stop.
  virtual bool Finish() { return true; }
};

// The clock a pacer waits on: the executable's monotonic clock, a test's fake one.
class ReplayClock {
 public:
  virtual ~ReplayClock() = default;
  virtual int64_t Now() = 0;
  // Returns at `t_ns` or later; false when interrupted (the replay must stop).
  virtual bool SleepUntil(int64_t t_ns) = 0;
};

// The recorded timing, `rate` times faster: a message of log time t goes out (t - start) / rate
// after the pass started. Never early; after a delay, the messages already due go at once, so the
// replay is back on its schedule.
class TimedPacer : public Pacer {
 public:
  // rate > 0; throws std::invalid_argument otherwise.
  TimedPacer(ReplayClock& clock, double rate);
  void Start(int64_t start_log_time_ns) override;
  bool WaitFor(const ReplayMessage& m) override;

 private:
  ReplayClock& clock_;
  double rate_;
  int64_t start_log_time_ns_ = 0;
  int64_t start_ns_ = 0;
};

// One file of a recording (a split recording has several, in order) with its summary.
struct RecordingFile {
  std::string name;
  const mcap::ByteSource* source = nullptr;
  mcap::Summary summary;
};

struct ReplayOptions {
  bool loop = false;           // start again after the last message, until stopped
  int64_t start_offset_ns = 0;  // skip this much from the recording's first message
  std::vector<std::string> topics;  // empty: every topic
};

// The topics to publish and what their writers need (from each topic's first channel).
// Throws std::invalid_argument for a topic the recording lacks, or a channel's bad metadata.
std::map<std::string, ChannelInfo> ReplayTopics(const std::vector<RecordingFile>& files,
                                                const std::vector<std::string>& topics);

// The writers a replay of `topics` needs: one per recorded writer of each topic (its channels across
// the files, by ChannelInfo::writer), with the QoS of its channel.
using WriterKey = std::pair<std::string, int>;  // topic, writer
std::map<WriterKey, ChannelInfo> ReplayWriters(const std::vector<RecordingFile>& files,
                                               const std::vector<std::string>& topics);

struct ReplayResult {
  uint64_t published = 0;
  uint64_t skipped = 0;  // the pacer's Skips
  int passes = 0;  // passes completed
  bool stopped = false;  // the pacer asked to stop
};

// Publishes the messages of the selected topics from the start offset, file after file, in log-time
// order, each when the pacer says (`publish` runs after WaitFor, Published after it; Finish ends
// each pass). Throws mcap::FormatError when a chunk is corrupt (messages before it were published).
ReplayResult Replay(const std::vector<RecordingFile>& files, const ReplayOptions& options, Pacer& pacer,
                    const std::function<void(const ReplayMessage& m)>& publish);

}  // namespace asparagus::recording
