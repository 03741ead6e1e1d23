// recording/recorder.h: channels with their QoS and schema, splits by size and duration, drops when
// the queue is full, gaps in writers' sequences, write errors, chunks written by age.
#include "recording/recorder.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <set>
#include <thread>

#include "recording/replay.h"
#include "recording/test/memory_sink.h"
#include "tests/support/test_support.h"

namespace asparagus::recording {
namespace {

using namespace std::chrono_literals;
using testing::MemorySink;
constexpr int64_t kSecond = 1'000'000'000;

// The files a recorder opened, kept by the test.
struct Files {
  std::vector<std::shared_ptr<MemorySink>> sinks;
  std::mutex mutex;
  SinkFactory Factory(size_t capacity = SIZE_MAX) {
    return [this, capacity](int index) -> std::unique_ptr<mcap::ByteSink> {
      std::lock_guard<std::mutex> lock(mutex);
      EXPECT_EQ(index, static_cast<int>(sinks.size()));
      sinks.push_back(std::make_shared<MemorySink>(capacity));
      return std::make_unique<testing::SharedSink>(sinks.back());
    };
  }
};

TopicToRecord Topic(const std::string& name) {
  TopicToRecord t;
  t.topic = name;
  t.channel.dds_type = "pkg::msg::dds_::T_";
  t.channel.qos.reliability = EndpointQos::Reliability::kReliable;
  t.channel.qos.durability = EndpointQos::Durability::kTransientLocal;
  t.channel.qos.depth = 7;
  t.channel.qos_profile = "t_profile";
  t.schema_name = "pkg::msg::T";
  t.schema_text = "module pkg { module msg { struct T { uint8 x; }; }; };";
  return t;
}

RecordedSample Sample(int topic, uint64_t sequence, int64_t log_time_ns, size_t size, uint8_t writer = 1) {
  RecordedSample s;
  s.topic = topic;
  s.writer_guid[0] = writer;
  s.writer_sequence = sequence;
  s.log_time_ns = log_time_ns;
  s.publish_time_ns = log_time_ns - 5;
  s.bytes.assign(size, static_cast<uint8_t>(sequence));
  return s;
}

struct Read {
  mcap::Summary summary;
  std::vector<mcap::Message> messages;
  std::vector<std::vector<uint8_t>> data;
};

Read ReadAll(const std::vector<uint8_t>& bytes) {
  mcap::MemorySource source(bytes.data(), bytes.size());
  Read r;
  r.summary = mcap::ReadSummary(source);
  mcap::ReadMessages(source, r.summary, {}, [&](const mcap::Message& m) {
    r.messages.push_back(m);
    r.data.emplace_back(m.data, m.data + m.size);
    return true;
  });
  return r;
}

TEST(RecorderTest, TopicsBecomeChannelsWithTheirQosAndSchema) {
  Files files;
  {
    Recorder recorder(RecorderOptions{}, files.Factory());
    const int a = recorder.AddTopic(Topic("rt/a"));
    const int b = recorder.AddTopic(Topic("rt/b"));
    for (uint64_t i = 1; i <= 5; ++i) {
      ASSERT_TRUE(recorder.Offer(Sample(a, i, static_cast<int64_t>(i) * 1000, 10)));
      ASSERT_TRUE(recorder.Offer(Sample(b, i, static_cast<int64_t>(i) * 1000 + 1, 20)));
    }
    recorder.Stop();
    const RecorderStats stats = recorder.Stats();
    ASSERT_EQ(stats.topics.size(), 2u);
    EXPECT_EQ(stats.topics[1].written, 5u);
    EXPECT_EQ(stats.topics[1].bytes, 100u);
    EXPECT_EQ(stats.files, 1);
    EXPECT_EQ(stats.bytes_written, files.sinks[0]->bytes.size());
  }
  const Read r = ReadAll(files.sinks[0]->bytes);
  ASSERT_EQ(r.summary.channels.size(), 2u);
  const mcap::Channel& b = r.summary.channels.at(2);
  EXPECT_EQ(b.topic, "rt/b");
  EXPECT_EQ(b.message_encoding, "cdr");
  const std::map<std::string, std::string> metadata = {{"dds_type", "pkg::msg::dds_::T_"}, {"reliability", "reliable"},
                                                        {"durability", "transient_local"}, {"history", "keep_last"},
                                                        {"history_depth", "7"}, {"qos_profile", "t_profile"}};
  EXPECT_EQ(b.metadata, metadata);
  ASSERT_EQ(r.summary.schemas.size(), 1u);  // one schema for both channels of the type
  EXPECT_EQ(r.summary.schemas.at(1).name, "pkg::msg::T");
  EXPECT_EQ(b.schema_id, 1);
  ASSERT_EQ(r.messages.size(), 10u);
  EXPECT_EQ(r.messages[3].channel_id, 2);
  EXPECT_EQ(r.messages[3].sequence, 2u);
  EXPECT_EQ(r.messages[3].log_time_ns, 2001u);
  EXPECT_EQ(r.messages[3].publish_time_ns, 1996u);
  EXPECT_EQ(r.data[3], std::vector<uint8_t>(20, 2));
}

// Three cameras' tiles on one topic: three channels, so that a replay has three writers again.
TEST(RecorderTest, EachWriterOfATopicHasItsChannelInEveryFile) {
  Files files;
  RecorderOptions options;
  options.split_duration_ns = 10 * kSecond;
  {
    Recorder recorder(options, files.Factory());
    const int a = recorder.AddTopic(Topic("rt/a"));
    // Writers 7, 8, 9 in the first file; 9 and 8 only in the second (9 first).
    for (uint8_t w : {7, 8, 9}) ASSERT_TRUE(recorder.Offer(Sample(a, 1, w, 10, w)));
    for (uint8_t w : {9, 8}) ASSERT_TRUE(recorder.Offer(Sample(a, 2, 20 * kSecond + 10 - w, 10, w)));
    recorder.Stop();
  }
  ASSERT_EQ(files.sinks.size(), 2u);
  auto writer_of = [](const mcap::Channel& c) {
    const auto it = c.metadata.find("writer");
    return it == c.metadata.end() ? std::string("none") : it->second;
  };
  const std::map<uint64_t, std::string> expected = {{7, "none"}, {8, "1"}, {9, "2"}};  // by log time
  const Read first = ReadAll(files.sinks[0]->bytes);
  ASSERT_EQ(first.summary.channels.size(), 3u);
  for (const mcap::Message& m : first.messages) {
    const mcap::Channel& c = first.summary.channels.at(m.channel_id);
    EXPECT_EQ(c.topic, "rt/a");
    EXPECT_EQ(c.schema_id, 1);
    // The first writer's channel is the topic's (no "writer" key), the others are numbered.
    EXPECT_EQ(writer_of(c), expected.at(m.log_time_ns));
  }
  // Numbers hold across files: writer 9 is "2" again, though it came first in this one.
  const Read second = ReadAll(files.sinks[1]->bytes);
  ASSERT_EQ(second.messages.size(), 2u);
  EXPECT_EQ(writer_of(second.summary.channels.at(second.messages[0].channel_id)), "2");
  EXPECT_EQ(writer_of(second.summary.channels.at(second.messages[1].channel_id)), "1");
  mcap::MemorySource a(files.sinks[0]->bytes.data(), files.sinks[0]->bytes.size());
  mcap::MemorySource b(files.sinks[1]->bytes.data(), files.sinks[1]->bytes.size());
  const std::vector<RecordingFile> recording = {{"a", &a, first.summary}, {"b", &b, second.summary}};
  const std::map<WriterKey, ChannelInfo> writers = ReplayWriters(recording, {});
  ASSERT_EQ(writers.size(), 3u);
  EXPECT_EQ(writers.begin()->first, WriterKey("rt/a", 0));
  EXPECT_EQ(writers.rbegin()->first, WriterKey("rt/a", 2));
  EXPECT_EQ(writers.rbegin()->second.qos.depth, 7);
}

// A restarted recorder (or one run again with the same path) starts past the files there.
TEST(RecorderTest, TheFirstFileIsOnePastTheFilesThatExist) {
  std::set<std::string> present;
  auto exists = [&](const std::string& f) { return present.count(f) > 0; };
  bool split = false;
  EXPECT_EQ(FirstFreeIndex("/r/rec.mcap", &split, exists), 0);
  EXPECT_FALSE(split);
  present = {"/r/rec.mcap"};
  EXPECT_EQ(FirstFreeIndex("/r/rec.mcap", &split, exists), 1);
  EXPECT_TRUE(split);
  EXPECT_EQ(SplitFileName("/r/rec.mcap", split, 1), "/r/rec_001.mcap");
  present = {"/r/rec.mcap", "/r/rec_001.mcap", "/r/rec_002.mcap"};
  split = false;
  EXPECT_EQ(FirstFreeIndex("/r/rec.mcap", &split, exists), 3);
  present = {"/r/rec_000.mcap", "/r/rec_001.mcap"};
  split = true;
  EXPECT_EQ(FirstFreeIndex("/r/rec.mcap", &split, exists), 2);
  present.clear();
  EXPECT_EQ(FirstFreeIndex("/r/rec.mcap", &split, exists), 0);
  EXPECT_TRUE(split);
}

TEST(RecorderTest, ANewFileStartsBeforeAMessageThatWouldPassTheSize) {
  Files files;
  RecorderOptions options;
  options.writer.compression = mcap::Compression::kNone;
  options.split_size_bytes = 10000;
  Recorder recorder(options, files.Factory());
  const int a = recorder.AddTopic(Topic("rt/a"));
  for (uint64_t i = 1; i <= 50; ++i) ASSERT_TRUE(recorder.Offer(Sample(a, i, static_cast<int64_t>(i), 1000)));
  recorder.Stop();
  // Each file: magic + Header (45), Schema (103), Channel (200), then messages of 9 + 22 + 1000
  // bytes while they fit in 10000: (10000 - 348) / 1031 = 9 per file.
  ASSERT_EQ(files.sinks.size(), 6u);
  uint64_t next = 1;
  for (const auto& sink : files.sinks) {
    const Read r = ReadAll(sink->bytes);
    EXPECT_EQ(r.summary.channels.size(), 1u);
    for (const mcap::Message& m : r.messages) EXPECT_EQ(m.sequence, next++);
    EXPECT_EQ(r.messages.size(), &sink == &files.sinks.back() ? 5u : 9u);
  }
  EXPECT_EQ(next, 51u);
}

TEST(RecorderTest, ANewFileStartsAfterTheDuration) {
  Files files;
  RecorderOptions options;
  options.split_duration_ns = 10 * kSecond;
  Recorder recorder(options, files.Factory());
  const int a = recorder.AddTopic(Topic("rt/a"));
  for (int64_t i = 0; i < 100; ++i) ASSERT_TRUE(recorder.Offer(Sample(a, static_cast<uint64_t>(i + 1), i * kSecond, 8)));
  recorder.Stop();
  ASSERT_EQ(files.sinks.size(), 10u);
  for (size_t k = 0; k < files.sinks.size(); ++k) {
    const Read r = ReadAll(files.sinks[k]->bytes);
    ASSERT_EQ(r.messages.size(), 10u) << "file " << k;
    EXPECT_EQ(r.summary.statistics->message_start_time_ns, static_cast<uint64_t>(k * 10 * kSecond));
  }
}

TEST(RecorderTest, GapsInEachWritersSequenceAreCountedAsMissed) {
  Files files;
  Recorder recorder(RecorderOptions{}, files.Factory());
  const int a = recorder.AddTopic(Topic("rt/a"));
  for (uint64_t s : {1, 2, 5}) recorder.Offer(Sample(a, s, 0, 4, /*writer=*/1));
  for (uint64_t s : {7, 9, 8}) recorder.Offer(Sample(a, s, 0, 4, /*writer=*/2));  // 7 first seen; 8 late
  recorder.Stop();
  EXPECT_EQ(recorder.Stats().topics[0].missed, 2u + 1u);
  EXPECT_EQ(recorder.Stats().topics[0].written, 6u);
}

// Blocks the first chunk write until released, so the writing thread stalls.
struct StallingSink : mcap::ByteSink {
  void Write(const uint8_t* d, size_t n) override {
    std::unique_lock<std::mutex> lock(mutex);
    if (d[0] == 0x06 && !released) {
      entered = true;
      cv.notify_all();
      cv.wait(lock, [&] { return released; });
    }
    bytes.insert(bytes.end(), d, d + n);
  }
  void Truncate(uint64_t n) override { bytes.resize(n); }
  std::mutex mutex;
  std::condition_variable cv;
  bool entered = false, released = false;
  std::vector<uint8_t> bytes;
};

TEST(RecorderTest, SamplesBeyondTheQueueLimitAreDroppedAndCounted) {
  auto sink = std::make_shared<StallingSink>();
  RecorderOptions options;
  options.queue_limit_bytes = 10000;
  options.writer.chunk_size_bytes = 1;  // every message writes a chunk
  Recorder recorder(options, [&](int) {
    struct Forward : mcap::ByteSink {
      explicit Forward(std::shared_ptr<StallingSink> s) : s(std::move(s)) {}
      void Write(const uint8_t* d, size_t n) override { s->Write(d, n); }
      void Truncate(uint64_t n) override { s->Truncate(n); }
      std::shared_ptr<StallingSink> s;
    };
    return std::make_unique<Forward>(sink);
  });
  const int a = recorder.AddTopic(Topic("rt/a"));
  ASSERT_TRUE(recorder.Offer(Sample(a, 1, 0, 1000)));
  {
    std::unique_lock<std::mutex> lock(sink->mutex);
    ASSERT_TRUE(sink->cv.wait_for(lock, 10s, [&] { return sink->entered; }));
  }
  int accepted = 0;
  for (uint64_t i = 2; i <= 20; ++i) accepted += recorder.Offer(Sample(a, i, 0, 1000));
  EXPECT_EQ(accepted, 9);  // with the one being written, 10 x 1000 bytes fill the queue
  EXPECT_EQ(recorder.Stats().queue_bytes, 10000u);
  {
    std::lock_guard<std::mutex> lock(sink->mutex);
    sink->released = true;
    sink->cv.notify_all();
  }
  recorder.Stop();
  const RecorderStats stats = recorder.Stats();
  EXPECT_EQ(stats.topics[0].offered, 20u);
  EXPECT_EQ(stats.topics[0].written, 10u);
  EXPECT_EQ(stats.topics[0].dropped, 10u);
  EXPECT_EQ(stats.topics[0].missed, 0u);
  EXPECT_EQ(stats.queue_bytes_max, 10000u);
  EXPECT_EQ(ReadAll(sink->bytes).messages.size(), 10u);
}

TEST(RecorderTest, AWriteErrorEndsTheFileAndDropsTheRest) {
  Files files;
  RecorderOptions options;
  options.writer.chunk_size_bytes = 2000;
  options.writer.compression = mcap::Compression::kNone;
  Recorder recorder(options, files.Factory(20000));
  const int a = recorder.AddTopic(Topic("rt/a"));
  for (uint64_t i = 1; i <= 100; ++i) recorder.Offer(Sample(a, i, static_cast<int64_t>(i), 500));
  ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return recorder.Error().has_value(); }, 10s));
  EXPECT_EQ(*recorder.Error(),
            "memory sink: No space left on device (the file ends with its last complete chunk and its summary)");
  EXPECT_FALSE(recorder.Offer(Sample(a, 101, 101, 500)));
  recorder.Stop();
  const RecorderStats stats = recorder.Stats();
  EXPECT_EQ(stats.topics[0].written + stats.topics[0].dropped, 101u);
  const Read r = ReadAll(files.sinks[0]->Copy());
  // What the file holds is what was counted written, minus the chunk cut back.
  EXPECT_GT(r.messages.size(), 20u);
  EXPECT_LE(r.messages.size(), stats.topics[0].written);
  for (size_t i = 0; i < r.messages.size(); ++i) EXPECT_EQ(r.messages[i].sequence, i + 1);
}

TEST(RecorderTest, TickWritesAChunkOnceItIsOld) {
  Files files;
  RecorderOptions options;
  options.chunk_max_age_ns = kSecond;
  Recorder recorder(options, files.Factory());
  const int a = recorder.AddTopic(Topic("rt/a"));
  recorder.Offer(Sample(a, 1, 10 * kSecond, 100));
  auto chunks = [&] {
    const std::vector<uint8_t> bytes = files.sinks[0]->Copy();
    mcap::MemorySource source(bytes.data(), bytes.size());
    std::optional<mcap::FormatError> stopped;
    return mcap::RecoverSummary(source, &stopped).chunks.size();
  };
  recorder.Tick(10 * kSecond + kSecond / 2);
  // The tick is handled after the sample (one queue): the schema and channel are there, no chunk.
  ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return files.sinks[0]->Copy().size() > 300; }, 10s));
  EXPECT_EQ(chunks(), 0u);
  recorder.Tick(11 * kSecond);
  EXPECT_TRUE(asparagus::testing::WaitUntil([&] { return chunks() == 1; }, 10s));
}

// camera_node's frames: the payload is made on the writing thread, the queue counts the size the
// offerer announced meanwhile, and a channel that is not a DDS topic's has the metadata given.
TEST(RecorderTest, ADeferredPayloadIsMadeOnTheWritingThreadAndCountedAtItsAnnouncedSize) {
  Files files;
  RecorderOptions options;
  options.queue_limit_bytes = 1000;
  Recorder recorder(options, files.Factory());
  TopicToRecord t = Topic("camera_frames/cam0");
  t.metadata = {{"dds_type", "pkg::msg::dds_::T_"}, {"camera_id", "cam0"}};
  const int a = recorder.AddTopic(t);
  std::mutex mutex;
  std::condition_variable go;
  bool may_serialize = false;
  std::vector<std::thread::id> serialized_on;
  auto deferred = [&](uint64_t sequence, uint8_t value) {
    RecordedSample s = Sample(a, sequence, static_cast<int64_t>(sequence) * kSecond, 0);
    s.deferred_bytes = 600;
    s.serialize = [&, value](std::vector<uint8_t>* bytes) {
      std::unique_lock<std::mutex> lock(mutex);
      go.wait(lock, [&] { return may_serialize; });
      serialized_on.push_back(std::this_thread::get_id());
      bytes->assign(5, value);
    };
    return s;
  };
  EXPECT_TRUE(recorder.Offer(deferred(1, 7)));
  EXPECT_FALSE(recorder.Offer(deferred(2, 8)));  // 600 + 600 > 1000 while the first waits
  {
    std::lock_guard<std::mutex> lock(mutex);
    may_serialize = true;
  }
  go.notify_all();
  recorder.Stop();
  ASSERT_EQ(serialized_on.size(), 1u);
  EXPECT_NE(serialized_on[0], std::this_thread::get_id());
  const RecorderStats stats = recorder.Stats();
  EXPECT_EQ(stats.topics[0].written, 1u);
  EXPECT_EQ(stats.topics[0].dropped, 1u);
  EXPECT_EQ(stats.topics[0].bytes, 5u);
  EXPECT_EQ(stats.queue_bytes, 0u);
  const Read r = ReadAll(files.sinks[0]->Copy());
  ASSERT_EQ(r.data.size(), 1u);
  EXPECT_EQ(r.data[0], std::vector<uint8_t>(5, 7));
  const std::map<std::string, std::string> metadata = {{"dds_type", "pkg::msg::dds_::T_"}, {"camera_id", "cam0"}};
  EXPECT_EQ(r.summary.channels.begin()->second.metadata, metadata);
}

}  // namespace
}  // namespace asparagus::recording
