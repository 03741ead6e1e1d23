// The recorder's logic without DDS, files or clock: samples offered from any thread go through a
// bounded queue to one writing thread that puts them in MCAP files (recording/mcap.h), one channel
// per writer of each topic, split by size or duration. It counts what it drops (queue full, or
// after a write error) and what never reached it (gaps in each writer's sequence numbers).
// recording/node/ wires it to DDS and files.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "recording/channel_info.h"
#include "recording/mcap.h"

namespace asparagus::recording {

struct TopicToRecord {
  std::string topic;
  ChannelInfo channel;  // DDS type, QoS and profile: the channel's metadata
  // The IDL type name and its self-contained IDL (MCAP `omgidl`); an empty name: no schema.
  std::string schema_name;
  std::string schema_text;
  // The channel's metadata when it is not a DDS topic's (camera_node's frames); empty:
  // ToMetadata(channel).
  std::map<std::string, std::string> metadata;
};

struct RecorderOptions {
  mcap::WriterOptions writer;
  // A new file starts before a message that would take the file past this size (0: never) or
  // that comes this long after the file's first message (0: never).
  uint64_t split_size_bytes = 0;
  int64_t split_duration_ns = 0;
  // Samples waiting for the writing thread beyond this many bytes are dropped (and counted).
  uint64_t queue_limit_bytes = uint64_t{1} << 30;
  // Tick() writes the open chunk once its first message is this old, so a crash loses at most
  // this much of a slow topic.
  int64_t chunk_max_age_ns = 1'000'000'000;
  // The writing thread's nice value (Linux sets it per thread; 0: the process's): camera_node's
  // frames use 10, so that serializing and compressing take only the CPU its frame path leaves.
  int writer_nice = 0;
};

// One sample as it came off the wire.
struct RecordedSample {
  int topic = -1;  // an id from AddTopic
  std::array<uint8_t, 16> writer_guid{};
  uint64_t writer_sequence = 0;  // the writer's, from 1
  int64_t log_time_ns = 0;       // when it was received
  int64_t publish_time_ns = 0;   // the writer's source stamp
  std::vector<uint8_t> bytes;    // the serialized payload (encapsulation header included)
  // When set, the payload is made on the writing thread (into `bytes`, just before it is
  // written), so that serializing costs the offering thread nothing (camera_node's frame path);
  // `deferred_bytes` is what it counts in the queue meanwhile.
  std::function<void(std::vector<uint8_t>* bytes)> serialize;
  uint64_t deferred_bytes = 0;
};

struct TopicCounts {
  std::string topic;
  uint64_t offered = 0;  // samples handed to Offer
  uint64_t written = 0;  // in complete chunks or the open one
  uint64_t dropped = 0;  // refused: queue full, or the recording had failed
  uint64_t missed = 0;   // skipped sequence numbers of its writers: lost before the recorder
  uint64_t bytes = 0;    // payload bytes written
};

struct RecorderStats {
  std::vector<TopicCounts> topics;  // in AddTopic order
  int files = 0;                    // files opened so far
  uint64_t bytes_written = 0;       // complete records in all files
  uint64_t queue_bytes = 0;         // waiting now
  uint64_t queue_bytes_max = 0;
};

// True when `topic` is one of `patterns`: a name, or a prefix ending in '*' ("rt/asparagus/*").
bool TopicMatches(const std::vector<std::string>& patterns, const std::string& topic);

// The n-th file of a recording at `path`: `path` itself when it is not split, else the index
// before its extension (rec.mcap -> rec_000.mcap, rec_001.mcap, ...).
std::string SplitFileName(const std::string& path, bool split, int index);

// The index of a recording's first file (SplitFileName) such that no file of it overwrites one
// that `exists` (a recorder restarted after a crash, or run again with the same path, keeps what
// was recorded): 0 when nothing is there, else one past the files present, which a recorder numbers
// without gaps (a gap ends the search). An unsplit recording whose file exists goes on as a split
// one (`*split` becomes true): rec.mcap, then rec_001.mcap.
int FirstFreeIndex(const std::string& path, bool* split, const std::function<bool(const std::string&)>& exists);

// Opens the n-th file of the recording (n = 0, 1, ...); throws std::runtime_error when it cannot.
using SinkFactory = std::function<std::unique_ptr<mcap::ByteSink>(int index)>;

class Recorder {
 public:
  // Opens the first file (a failure throws here) and starts the writing thread.
  Recorder(RecorderOptions options, SinkFactory open_file);
  // Stop().
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Thread-safe. The topic's channel is written before its first message; returns its id.
  int AddTopic(const TopicToRecord& topic);
  // Thread-safe; false when the sample was dropped.
  bool Offer(RecordedSample&& sample);
  // Writes the open chunk when it is older than chunk_max_age_ns at `now_ns` (log-time clock).
  void Tick(int64_t now_ns);
  // Writes what is queued and ends the file (summary, footer). Idempotent.
  void Stop();

  // The first write error, after which the file was ended at its last complete chunk and every
  // sample is dropped; nullopt while all is well.
  std::optional<std::string> Error() const;
  RecorderStats Stats() const;

 private:
  struct File;
  void Loop();
  void WriteSample(const RecordedSample& s);
  uint16_t ChannelOf(const RecordedSample& s);
  void OpenFile();
  void RegisterTopics();
  void Fail(const std::string& error);

  const RecorderOptions options_;
  SinkFactory open_file_;
  std::unique_ptr<File> file_;  // writing thread only (and the constructor)
  std::vector<std::vector<std::array<uint8_t, 16>>> writers_of_topic_;  // writing thread: by topic id, first seen first

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<RecordedSample> queue_;
  std::vector<TopicToRecord> topics_;
  std::vector<TopicCounts> counts_;
  std::vector<std::map<std::array<uint8_t, 16>, uint64_t>> last_sequence_;  // per topic, per writer
  RecorderStats totals_;
  std::optional<std::string> error_;
  std::optional<int64_t> tick_ns_;
  bool stop_ = false;
  bool stopped_ = false;
  std::thread thread_;
};

}  // namespace asparagus::recording
