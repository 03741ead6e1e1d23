// recording/replay.h: the recorded timing at a rate, the start offset, loops, topic selection,
// split files in sequence, channels without the metadata a replay needs, a corrupt chunk.
#include "recording/replay.h"

#include <gtest/gtest.h>

#include "recording/test/memory_sink.h"

namespace asparagus::recording {
namespace {

using testing::MemorySink;
constexpr int64_t kMs = 1'000'000;

// Time moves only when the replay sleeps; publishes are stamped with it.
class FakeClock : public ReplayClock {
 public:
  int64_t Now() override { return now; }
  bool SleepUntil(int64_t t) override {
    if (sleeps_left-- == 0) return false;
    now = std::max(now, t);
    return true;
  }
  int64_t now = 5000 * kMs;
  int sleeps_left = -1;  // < 0: never interrupted
};

ChannelInfo Info() {
  ChannelInfo info;
  info.dds_type = "pkg::msg::dds_::T_";
  info.qos.reliability = EndpointQos::Reliability::kReliable;
  info.qos.depth = 3;
  return info;
}

// A file with `messages` (topic, log time in ms); sequence numbers count up from `first_sequence`.
std::vector<uint8_t> Recording(const std::vector<std::pair<std::string, int64_t>>& messages, uint32_t first_sequence = 0,
                               uint64_t chunk_bytes = 1 << 20) {
  MemorySink sink;
  mcap::WriterOptions options;
  options.chunk_size_bytes = chunk_bytes;
  mcap::Writer w(sink, options);
  std::map<std::string, uint16_t> channels;
  for (const auto& [topic, time] : messages) {
    if (!channels.count(topic)) channels[topic] = w.AddChannel(0, topic, "cdr", ToMetadata(Info()));
    const uint8_t byte = 7;
    w.Write(mcap::Message{channels[topic], first_sequence++, static_cast<uint64_t>(time * kMs),
                          static_cast<uint64_t>(time * kMs), &byte, 1});
  }
  w.Close();
  return sink.bytes;
}

struct Played {
  std::vector<std::string> topics;
  std::vector<uint32_t> sequences;
  std::vector<int64_t> at_ms;  // clock time of each publish, from the replay's start
};

struct Replayer {
  std::vector<std::vector<uint8_t>> bytes;
  std::vector<std::unique_ptr<mcap::MemorySource>> sources;
  std::vector<RecordingFile> files;
  explicit Replayer(std::vector<std::vector<uint8_t>> recordings) : bytes(std::move(recordings)) {
    for (const auto& b : bytes) {
      sources.push_back(std::make_unique<mcap::MemorySource>(b.data(), b.size()));
      files.push_back(RecordingFile{"f", sources.back().get(), mcap::ReadSummary(*sources.back())});
    }
  }
  Played Run(const ReplayOptions& options, double rate, FakeClock& clock, ReplayResult* result = nullptr) {
    TimedPacer pacer(clock, rate);
    Played p;
    const int64_t start = clock.now;
    const ReplayResult r = Replay(files, options, pacer, [&](const ReplayMessage& m) {
      p.topics.push_back(m.topic);
      p.sequences.push_back(m.message.sequence);
      p.at_ms.push_back((clock.now - start) / kMs);
    });
    if (result != nullptr) *result = r;
    return p;
  }
};

TEST(ReplayTest, MessagesKeepTheRecordedTimingAtTheRate) {
  Replayer replayer({Recording({{"rt/a", 1000}, {"rt/b", 1100}, {"rt/a", 1250}, {"rt/b", 1700}})});
  FakeClock clock;
  const Played at_1 = replayer.Run({}, 1.0, clock);
  EXPECT_EQ(at_1.at_ms, (std::vector<int64_t>{0, 100, 250, 700}));
  EXPECT_EQ(at_1.topics, (std::vector<std::string>{"rt/a", "rt/b", "rt/a", "rt/b"}));
  const Played at_2 = replayer.Run({}, 2.0, clock);
  EXPECT_EQ(at_2.at_ms, (std::vector<int64_t>{0, 50, 125, 350}));
  const Played at_half = replayer.Run({}, 0.5, clock);
  EXPECT_EQ(at_half.at_ms, (std::vector<int64_t>{0, 200, 500, 1400}));
}

TEST(ReplayTest, TheStartOffsetSkipsTheBeginning) {
  Replayer replayer({Recording({{"rt/a", 1000}, {"rt/b", 1100}, {"rt/a", 1250}, {"rt/b", 1700}})});
  FakeClock clock;
  ReplayOptions options;
  options.start_offset_ns = 120 * kMs;
  const Played p = replayer.Run(options, 1.0, clock);
  EXPECT_EQ(p.sequences, (std::vector<uint32_t>{2, 3}));
  EXPECT_EQ(p.at_ms, (std::vector<int64_t>{130, 580}));
}

TEST(ReplayTest, ALoopStartsAgainUntilThePacerStops) {
  Replayer replayer({Recording({{"rt/a", 0}, {"rt/a", 10}, {"rt/a", 20}})});
  FakeClock clock;
  clock.sleeps_left = 7;
  ReplayOptions options;
  options.loop = true;
  ReplayResult result;
  const Played p = replayer.Run(options, 1.0, clock, &result);
  EXPECT_EQ(p.sequences, (std::vector<uint32_t>{0, 1, 2, 0, 1, 2, 0}));
  EXPECT_EQ(p.at_ms, (std::vector<int64_t>{0, 10, 20, 20, 30, 40, 40}));
  EXPECT_EQ(result.passes, 2);
  EXPECT_TRUE(result.stopped);
  EXPECT_EQ(result.published, 7u);
}

TEST(ReplayTest, OnlyTheChosenTopicsArePublished) {
  Replayer replayer({Recording({{"rt/a", 0}, {"rt/b", 10}, {"rt/a", 20}, {"rt/c", 30}})});
  FakeClock clock;
  ReplayOptions options;
  options.topics = {"rt/c", "rt/b"};
  EXPECT_EQ(replayer.Run(options, 1.0, clock).sequences, (std::vector<uint32_t>{1, 3}));
  EXPECT_EQ(ReplayTopics(replayer.files, {"rt/b"}).at("rt/b").qos.depth, 3);
  options.topics = {"rt/d"};
  try {
    replayer.Run(options, 1.0, clock);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "the recording has no topic rt/d");
  }
}

// A pacer that skips rt/b, counts its calls and may stop at the end of a pass.
class SkippingPacer : public Pacer {
 public:
  void Start(int64_t) override { ++starts; }
  bool Skips(const ReplayMessage& m) override { return m.topic == "rt/b"; }
  bool WaitFor(const ReplayMessage& m) override {
    waited.push_back(m.topic);
    return true;
  }
  bool Finish() override { return ++finishes < finish_stops_at; }
  int starts = 0, finishes = 0, finish_stops_at = 1000;
  std::vector<std::string> waited;
};

TEST(ReplayTest, APacersSkippedMessagesAreNotPublishedAndFinishEndsEachPass) {
  Replayer replayer({Recording({{"rt/a", 0}, {"rt/b", 10}, {"rt/a", 20}})});
  SkippingPacer pacer;
  pacer.finish_stops_at = 2;
  ReplayOptions options;
  options.loop = true;
  std::vector<uint32_t> published;
  const ReplayResult r = Replay(replayer.files, options, pacer, [&](const ReplayMessage& m) {
    EXPECT_EQ(m.writer, 0);
    published.push_back(m.message.sequence);
  });
  EXPECT_EQ(published, (std::vector<uint32_t>{0, 2, 0, 2}));
  EXPECT_EQ(pacer.waited, (std::vector<std::string>{"rt/a", "rt/a", "rt/a", "rt/a"}));
  EXPECT_EQ(r.skipped, 2u);
  EXPECT_EQ(r.passes, 1);  // the second pass's Finish stopped the replay
  EXPECT_TRUE(r.stopped);
}

TEST(ReplayTest, SplitFilesPlayAsOneRecording) {
  Replayer replayer({Recording({{"rt/a", 0}, {"rt/a", 100}}, 0), Recording({{"rt/a", 200}, {"rt/b", 250}}, 2)});
  FakeClock clock;
  const Played p = replayer.Run({}, 1.0, clock);
  EXPECT_EQ(p.sequences, (std::vector<uint32_t>{0, 1, 2, 3}));
  EXPECT_EQ(p.at_ms, (std::vector<int64_t>{0, 100, 200, 250}));
}

TEST(ReplayTest, AChannelWithoutItsDdsTypeIsNamed) {
  MemorySink sink;
  mcap::Writer w(sink);
  std::map<std::string, std::string> metadata = ToMetadata(Info());
  metadata.erase("dds_type");
  w.AddChannel(0, "rt/a", "cdr", metadata);
  metadata = ToMetadata(Info());
  metadata["durability"] = "forever";
  w.AddChannel(0, "rt/b", "cdr", metadata);
  w.Close();
  mcap::MemorySource source(sink.bytes.data(), sink.bytes.size());
  const std::vector<RecordingFile> files = {{"f", &source, mcap::ReadSummary(source)}};
  try {
    ReplayTopics(files, {});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "channel 1 (rt/a) has no metadata 'dds_type'");
  }
  mcap::Channel b = files[0].summary.channels.at(2);
  EXPECT_THROW(FromChannel(b), std::invalid_argument);
  try {
    FromChannel(b);
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "channel 2 (rt/b): metadata 'durability' is 'forever'");
  }
}

TEST(ReplayTest, ACorruptChunkStopsTheReplayAfterTheMessagesBeforeIt) {
  std::vector<std::pair<std::string, int64_t>> messages;
  for (int i = 0; i < 40; ++i) messages.emplace_back("rt/a", i);
  Replayer replayer({Recording(messages, 0, 200)});
  const mcap::ChunkIndex& second = replayer.files[0].summary.chunks.at(1);
  replayer.bytes[0][second.chunk_start_offset + second.chunk_length - 10] ^= 0x01;  // in its compressed records
  FakeClock clock;
  Played p;
  TimedPacer pacer(clock, 1.0);
  try {
    Replay(replayer.files, {}, pacer, [&](const ReplayMessage& m) { p.sequences.push_back(m.message.sequence); });
    FAIL() << "no error";
  } catch (const mcap::FormatError& e) {
    EXPECT_EQ(e.offset(), second.chunk_start_offset);
  }
  std::vector<uint32_t> first_chunk;
  for (uint32_t i = 0; i < p.sequences.size(); ++i) first_chunk.push_back(i);
  EXPECT_EQ(p.sequences, first_chunk);
  EXPECT_FALSE(p.sequences.empty());
}

}  // namespace
}  // namespace asparagus::recording
