// recording/mcap.h against the MCAP specification: byte layout, CRCs (a bitwise CRC-32 here, not
// the library's), round trips in every compression, files cut short or corrupted at every byte, a
// sink that fails, a writer killed mid-run and a file-size limit.
#include "recording/mcap.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>

#include "recording/file_io.h"
#include "recording/test/memory_sink.h"
#include "tests/support/test_support.h"

namespace asparagus::recording::mcap {
namespace {

using recording::testing::MemorySink;

using namespace std::chrono_literals;

// CRC-32/ISO-HDLC, bit by bit: the reference the spec names (zlib's polynomial).
uint32_t ReferenceCrc32(const uint8_t* p, size_t n) {
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

uint64_t U64At(const std::vector<uint8_t>& b, size_t at) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(b[at + i]) << (8 * i);
  return v;
}
uint32_t U32At(const std::vector<uint8_t>& b, size_t at) { return static_cast<uint32_t>(U64At(b, at) & 0xFFFFFFFFu); }

// Message i of a test recording: channel 1 + i % 3, log time 1000 + 10 i, size 1 + (i * 37) % 300,
// content a function of i and the position.
std::vector<uint8_t> Payload(int i) {
  std::vector<uint8_t> p(1 + (i * 37) % 300);
  for (size_t k = 0; k < p.size(); ++k) p[k] = static_cast<uint8_t>(i * 7 + k * 13);
  return p;
}

void WriteTestMessages(Writer& w, int count) {
  const uint16_t schema = w.AddSchema("pkg::msg::T", "omgidl", "module pkg { module msg { struct T { uint8 x; }; }; };");
  for (int c = 0; c < 3; ++c) w.AddChannel(schema, "rt/topic" + std::to_string(c), "cdr", {{"reliability", "reliable"}});
  for (int i = 0; i < count; ++i) {
    const std::vector<uint8_t> p = Payload(i);
    Message m;
    m.channel_id = static_cast<uint16_t>(1 + i % 3);
    m.sequence = static_cast<uint32_t>(i);
    m.log_time_ns = 1000 + 10 * static_cast<uint64_t>(i);
    m.publish_time_ns = m.log_time_ns - 1;
    m.data = p.data();
    m.size = p.size();
    w.Write(m);
  }
}

std::vector<uint8_t> TestFile(Compression compression, int count, uint64_t chunk_bytes = 2000) {
  MemorySink sink;
  WriterOptions options;
  options.compression = compression;
  options.chunk_size_bytes = chunk_bytes;
  Writer w(sink, options);
  WriteTestMessages(w, count);
  w.Close();
  return sink.bytes;
}

// The sequence numbers read, in order.
std::vector<uint32_t> Sequences(const ByteSource& source, const Summary& summary, const MessageQuery& query = {}) {
  std::vector<uint32_t> out;
  ReadMessages(source, summary, query, [&](const Message& m) {
    const std::vector<uint8_t> expected = Payload(static_cast<int>(m.sequence));
    EXPECT_EQ(std::vector<uint8_t>(m.data, m.data + m.size), expected) << "message " << m.sequence;
    EXPECT_EQ(m.log_time_ns, 1000 + 10 * static_cast<uint64_t>(m.sequence));
    EXPECT_EQ(m.channel_id, 1 + m.sequence % 3);
    out.push_back(m.sequence);
    return true;
  });
  return out;
}

std::vector<uint32_t> Iota(uint32_t n) {
  std::vector<uint32_t> v(n);
  for (uint32_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

TEST(McapTest, AnEmptyFileIsLaidOutAsTheSpecSays) {
  MemorySink sink;
  WriterOptions options;
  options.compression = Compression::kNone;
  options.profile = "p";
  options.library = "lib";
  Writer w(sink, options);
  w.Close();
  const std::vector<uint8_t>& b = sink.bytes;
  // magic 8 | Header 9 + (4 + 1) + (4 + 3) | Data End 9 + 4 | Statistics 9 + 46 | Summary Offset
  // 9 + 17 | Footer 9 + 20 | magic 8.
  ASSERT_EQ(b.size(), 8u + 21 + 13 + 55 + 26 + 29 + 8);
  const uint8_t magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  EXPECT_EQ(std::memcmp(b.data(), magic, 8), 0);
  EXPECT_EQ(std::memcmp(b.data() + b.size() - 8, magic, 8), 0);
  EXPECT_EQ(b[8], 0x01);
  EXPECT_EQ(U64At(b, 9), 12u);
  EXPECT_EQ(std::string(b.begin() + 21, b.begin() + 22), "p");
  EXPECT_EQ(std::string(b.begin() + 26, b.begin() + 29), "lib");
  EXPECT_EQ(b[29], 0x0F);  // Data End, with the CRC of everything before it
  EXPECT_EQ(U32At(b, 38), ReferenceCrc32(b.data(), 29));
  EXPECT_EQ(b[42], 0x0B);  // Statistics: all zero for an empty file
  EXPECT_EQ(b[97], 0x0E);  // Summary Offset of the Statistics group
  EXPECT_EQ(b[106], 0x0B);
  EXPECT_EQ(U64At(b, 107), 42u);
  EXPECT_EQ(U64At(b, 115), 55u);
  const size_t footer = b.size() - 8 - 29;
  EXPECT_EQ(b[footer], 0x02);
  EXPECT_EQ(U64At(b, footer + 9), 42u);   // summary_start
  EXPECT_EQ(U64At(b, footer + 17), 97u);  // summary_offset_start
  EXPECT_EQ(U32At(b, footer + 25), ReferenceCrc32(b.data() + 42, footer + 25 - 42));
  MemorySource source(b.data(), b.size());
  const Summary s = ReadSummary(source);
  EXPECT_EQ(s.profile, "p");
  EXPECT_EQ(s.library, "lib");
  ASSERT_TRUE(s.statistics.has_value());
  EXPECT_EQ(s.statistics->message_count, 0u);
  EXPECT_TRUE(s.chunks.empty());
}

TEST(McapTest, ChunksCarryTheirRecordsCrcAndTheDataEndCoversTheDataSection) {
  for (Compression c : {Compression::kNone, Compression::kLz4, Compression::kZstd}) {
    const std::vector<uint8_t> b = TestFile(c, 30, 1 << 20);  // one chunk
    MemorySource source(b.data(), b.size());
    const Summary s = ReadSummary(source);
    ASSERT_EQ(s.chunks.size(), 1u) << CompressionOption(c);
    const ChunkIndex& chunk = s.chunks[0];
    EXPECT_EQ(chunk.compression, c == Compression::kNone ? "" : CompressionOption(c));
    EXPECT_EQ(b[chunk.chunk_start_offset], 0x06);
    // Uncompressed, the records are the chunk's tail: their CRC is the one the chunk stores.
    const size_t crc_at = chunk.chunk_start_offset + 9 + 24;
    if (c == Compression::kNone) {
      const size_t records = chunk.chunk_start_offset + chunk.chunk_length - chunk.uncompressed_size;
      EXPECT_EQ(U32At(b, crc_at), ReferenceCrc32(b.data() + records, chunk.uncompressed_size));
    }
    // Data End sits just before the summary and holds the CRC of all bytes before it.
    const uint64_t summary_start = U64At(b, b.size() - 8 - 20);
    EXPECT_EQ(b[summary_start - 13], 0x0F);
    EXPECT_EQ(U32At(b, summary_start - 4), ReferenceCrc32(b.data(), summary_start - 13)) << CompressionOption(c);
    // One Message Index per channel right after the chunk, as the chunk index says.
    ASSERT_EQ(chunk.message_index_offsets.size(), 3u);
    EXPECT_EQ(chunk.message_index_offsets.begin()->second, chunk.chunk_start_offset + chunk.chunk_length);
    for (const auto& [channel, offset] : chunk.message_index_offsets) {
      EXPECT_EQ(b[offset], 0x07);
      EXPECT_EQ(b[offset + 9], channel);
      EXPECT_EQ(U32At(b, offset + 11), 10u * 16);  // 10 messages per channel, 16 bytes each
    }
  }
}

TEST(McapTest, EveryMessageComesBackInEveryCompression) {
  for (Compression c : {Compression::kNone, Compression::kLz4, Compression::kZstd}) {
    const std::vector<uint8_t> b = TestFile(c, 500);
    MemorySource source(b.data(), b.size());
    const Summary s = ReadSummary(source);
    ASSERT_TRUE(s.statistics.has_value());
    EXPECT_EQ(s.statistics->message_count, 500u);
    EXPECT_EQ(s.statistics->channel_count, 3u);
    EXPECT_EQ(s.statistics->schema_count, 1u);
    EXPECT_EQ(s.statistics->chunk_count, s.chunks.size());
    EXPECT_GT(s.chunks.size(), 10u);
    EXPECT_EQ(s.statistics->message_start_time_ns, 1000u);
    EXPECT_EQ(s.statistics->message_end_time_ns, 1000u + 10 * 499);
    EXPECT_EQ(s.statistics->channel_message_counts.at(2), 167u);  // i % 3 == 1 for i < 500
    ASSERT_EQ(s.channels.size(), 3u);
    EXPECT_EQ(s.channels.at(3).topic, "rt/topic2");
    EXPECT_EQ(s.channels.at(3).metadata.at("reliability"), "reliable");
    EXPECT_EQ(s.schemas.at(1).encoding, "omgidl");
    EXPECT_EQ(Sequences(source, s), Iota(500)) << CompressionOption(c);
  }
}

TEST(McapTest, QueriesSelectChannelsAndAStartTime) {
  const std::vector<uint8_t> b = TestFile(Compression::kZstd, 300);
  MemorySource source(b.data(), b.size());
  const Summary s = ReadSummary(source);
  MessageQuery q;
  q.channels = {2};
  q.start_time_ns = 1000 + 10 * 100;
  std::vector<uint32_t> expected;
  for (uint32_t i = 100; i < 300; ++i) {
    if (i % 3 == 1) expected.push_back(i);
  }
  EXPECT_EQ(Sequences(source, s, q), expected);
}

TEST(McapTest, OverlappingChunksAreReadInLogTimeOrder) {
  MemorySink sink;
  WriterOptions options;
  options.compression = Compression::kLz4;
  Writer w(sink, options);
  const uint16_t channel = w.AddChannel(0, "t", "cdr", {});
  const uint8_t byte = 0;
  for (const std::vector<uint64_t>& chunk : {std::vector<uint64_t>{30, 10, 50}, {20, 40}, {5}}) {
    for (uint64_t t : chunk) w.Write(Message{channel, static_cast<uint32_t>(t), t, t, &byte, 1});
    w.FlushChunk();
  }
  w.Close();
  MemorySource source(sink.bytes.data(), sink.bytes.size());
  std::vector<uint64_t> times;
  ReadMessages(source, ReadSummary(source), {}, [&](const Message& m) {
    times.push_back(m.log_time_ns);
    return true;
  });
  EXPECT_EQ(times, (std::vector<uint64_t>{5, 10, 20, 30, 40, 50}));
}


TEST(McapTest, AFileCutAnywhereKeepsItsCompleteChunks) {
  const std::vector<uint8_t> b = TestFile(Compression::kZstd, 60, 1500);
  MemorySource whole(b.data(), b.size());
  const Summary full = ReadSummary(whole);
  ASSERT_GT(full.chunks.size(), 4u);
  // Messages per chunk, in file order, from the full file's index.
  std::vector<uint32_t> per_chunk;
  for (const ChunkIndex& c : full.chunks) {
    MessageQuery q;
    q.start_time_ns = c.message_start_time_ns;
    q.end_time_ns = c.message_end_time_ns;
    per_chunk.push_back(static_cast<uint32_t>(Sequences(whole, full, q).size()));
  }
  const uint64_t summary_start = U64At(b, b.size() - 28);
  for (size_t length = 0; length < b.size(); ++length) {
    MemorySource cut(b.data(), length);
    EXPECT_THROW(ReadSummary(cut), FormatError) << "cut at " << length;
    std::optional<FormatError> stopped;
    Summary recovered;
    try {
      recovered = RecoverSummary(cut, &stopped);
    } catch (const FormatError& e) {
      EXPECT_LT(length, 8u + 9 + 8 + 36) << "cut at " << length << ": " << e.what();  // inside the Header
      continue;
    }
    uint32_t expected = 0;
    for (size_t i = 0; i < full.chunks.size(); ++i) {
      if (full.chunks[i].chunk_start_offset + full.chunks[i].chunk_length <= length) expected += per_chunk[i];
    }
    EXPECT_EQ(Sequences(cut, recovered), Iota(expected)) << "cut at " << length;
    // Cut inside the data section, reading stops at the record that is cut short.
    if (length < summary_start) {
      ASSERT_TRUE(stopped.has_value()) << "cut at " << length;
      EXPECT_LE(stopped->offset(), length);
      EXPECT_NE(stopped->reason().find("truncated"), std::string::npos) << stopped->reason();
    }
  }

}

TEST(McapTest, CorruptBytesAreFormatErrorsNeverCrashes) {
  for (Compression c : {Compression::kNone, Compression::kLz4, Compression::kZstd}) {
    const std::vector<uint8_t> good = TestFile(c, 40, 1000);
    for (size_t i = 0; i < good.size(); ++i) {
      std::vector<uint8_t> b = good;
      b[i] ^= 0x5A;
      MemorySource source(b.data(), b.size());
      try {
        const Summary s = ReadSummary(source);
        ReadMessages(source, s, {}, [](const Message&) { return true; });
      } catch (const FormatError&) {
        // expected for most bytes; anything else fails the test
      }
      std::optional<FormatError> stopped;
      try {
        const Summary s = RecoverSummary(source, &stopped);
        ReadMessages(source, s, {}, [](const Message&) { return true; });
      } catch (const FormatError&) {
      }
    }
  }
}

TEST(McapTest, ACorruptChunkIsNamedByItsOffset) {
  std::vector<uint8_t> b = TestFile(Compression::kNone, 60, 1500);
  MemorySource source(b.data(), b.size());
  const Summary s = ReadSummary(source);
  const ChunkIndex& third = s.chunks[2];
  b[third.chunk_start_offset + third.chunk_length - 5] ^= 0xFF;  // a message byte of the third chunk
  try {
    ReadMessages(source, s, {}, [](const Message&) { return true; });
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), third.chunk_start_offset);
    EXPECT_NE(e.reason().find("CRC mismatch"), std::string::npos) << e.what();
  }
}

TEST(McapTest, AForeignFileIsNamedAsNotMcap) {
  const std::string png = "\x89PNG\r\n\x1a\n and more";
  MemorySource source(reinterpret_cast<const uint8_t*>(png.data()), png.size());
  try {
    ReadSummary(source);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), 0u);
    EXPECT_EQ(e.reason(), "not an MCAP file: it starts with 89 50 4e 47 0d 0a 1a 0a, not the MCAP magic 89 4d 43 41 50 30 0d 0a");
  }
  MemorySource empty(nullptr, 0);
  EXPECT_THROW(ReadSummary(empty), FormatError);
}

// Found by fuzz/mcap_fuzzer: a Header record of length 0 made MemorySource::Read copy nothing into
// a null pointer (undefined behaviour, reported by UBSan in the Asan build type). It is refused as
// a Header too short for its profile.
TEST(McapTest, AnEmptyHeaderRecordIsAFormatError) {
  const uint8_t bytes[] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n', 0x01, 0, 0, 0, 0, 0, 0, 0, 0};
  MemorySource source(bytes, sizeof bytes);
  try {
    ReadSummary(source);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.offset(), 17u);
    EXPECT_NE(e.reason().find("Header"), std::string::npos) << e.what();
  }
  uint8_t none = 0;
  source.Read(17, 0, nullptr);  // nothing to copy: no pointer needed
  source.Read(17, 0, &none);
  EXPECT_THROW(source.Read(17, 1, &none), std::out_of_range);
}

// Without reservation a chunk that does not fit is cut back; the summary then fits where it was.
TEST(McapTest, AFailingSinkLeavesTheCompleteChunksAndASummary) {
  const std::vector<uint8_t> reference = TestFile(Compression::kNone, 200, 3000);
  MemorySink sink(6000);
  WriterOptions options;
  options.compression = Compression::kNone;
  options.chunk_size_bytes = 3000;
  Writer w(sink, options);
  EXPECT_THROW(WriteTestMessages(w, 200), std::runtime_error);
  EXPECT_TRUE(w.failed());
  EXPECT_EQ(sink.bytes.size(), w.committed_bytes());
  EXPECT_THROW(w.Write(Message{1, 0, 0, 0, nullptr, 0}), std::logic_error);
  w.Close();
  MemorySource source(sink.bytes.data(), sink.bytes.size());
  const Summary s = ReadSummary(source);
  ASSERT_EQ(s.chunks.size(), 1u);  // 3000-byte chunks: the second did not fit in 6000 bytes
  const std::vector<uint32_t> got = Sequences(source, s);
  EXPECT_EQ(got, Iota(static_cast<uint32_t>(got.size())));
  EXPECT_EQ(s.statistics->message_count, got.size());
  // The same bytes as the start of a file that had room.
  EXPECT_TRUE(std::equal(sink.bytes.begin(), sink.bytes.begin() + s.chunks[0].chunk_start_offset + s.chunks[0].chunk_length,
                         reference.begin()));
}

// With reservation the file's end always fits, however many chunks came before.
TEST(McapTest, AReservingSinkRefusesTheChunkThatLeavesNoRoomForTheEnd) {
  for (size_t capacity : {10000, 20000, 50000}) {
    MemorySink sink(capacity, /*reserves=*/true);
    WriterOptions options;
    options.compression = Compression::kZstd;
    options.chunk_size_bytes = 1000;
    Writer w(sink, options);
    EXPECT_THROW(WriteTestMessages(w, 100000), std::runtime_error);
    w.Close();
    MemorySource source(sink.bytes.data(), sink.bytes.size());
    const Summary s = ReadSummary(source);
    const std::vector<uint32_t> got = Sequences(source, s);
    EXPECT_GT(got.size(), 0u);
    EXPECT_EQ(got, Iota(static_cast<uint32_t>(got.size())));
    // It stopped at the first chunk (at most 1600 bytes with its indexes) for which the room left
    // was less than the chunk, the file's end and the writer's 4096-byte margin.
    const uint64_t end_bytes = sink.bytes.size() - (U64At(sink.bytes, sink.bytes.size() - 28) - 13);
    EXPECT_LE(capacity - sink.bytes.size(), 1600 + 4096 + end_bytes) << capacity;
  }
}

// Writes test messages to `path` forever (a child process); exits 3 when a write failed with
// `expected_error` and the file was then closed, 6 when closing failed too.
[[noreturn]] void WriteForever(const std::string& path, rlim_t file_size_limit, const char* expected_error = "") {
  if (file_size_limit != 0) {
    signal(SIGXFSZ, SIG_IGN);  // write(2) then fails with EFBIG, as a full disk fails with ENOSPC
    const rlimit limit{file_size_limit, file_size_limit};
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  try {
    FileSink sink(path);
    WriterOptions options;
    options.chunk_size_bytes = 4000;
    Writer w(sink, options);
    try {
      WriteTestMessages(w, 1 << 30);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "%s\n", e.what());
      if (std::string(e.what()).find(expected_error) == std::string::npos) _exit(4);
      try {
        w.Close();
      } catch (const std::runtime_error& close_error) {
        std::fprintf(stderr, "%s\n", close_error.what());
        _exit(6);
      }
      _exit(3);
    }
  } catch (...) {
    _exit(5);
  }
  _exit(0);
}

uint64_t FileSize(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
}

TEST(McapTest, AWriterKilledMidRunLeavesItsCompleteChunks) {
  asparagus::testing::TempDir dir;
  const std::string path = dir.path() + "/killed.mcap";
  const pid_t child = fork();
  if (child == 0) WriteForever(path, 0);
  ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return FileSize(path) > 200000; }, 20s));
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  FileSource source(path);
  EXPECT_THROW(ReadSummary(source), FormatError);
  std::optional<FormatError> stopped;
  const Summary s = RecoverSummary(source, &stopped);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_GT(s.chunks.size(), 20u);
  const std::vector<uint32_t> got = Sequences(source, s);
  EXPECT_EQ(got, Iota(static_cast<uint32_t>(got.size())));
  // Everything up to the end of the last complete chunk (and its indexes) was read.
  const ChunkIndex& last = s.chunks.back();
  EXPECT_GE(stopped->offset(), last.chunk_start_offset + last.chunk_length);
}

// RLIMIT_FSIZE refuses the chunk past the limit, and the file's end too (fallocate does not
// check the limit): the file ends after its last complete chunk, readable by recovery.
TEST(McapTest, AFileSizeLimitLeavesTheCompleteChunks) {
  asparagus::testing::TempDir dir;
  const std::string path = dir.path() + "/limited.mcap";
  const pid_t child = fork();
  if (child == 0) WriteForever(path, 300000, "File too large");
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 6) << "6: a write and then the file's end failed with 'File too large'";
  FileSource source(path);
  std::optional<FormatError> stopped;
  const Summary s = RecoverSummary(source, &stopped);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_EQ(stopped->offset(), source.Size());  // the end of a complete record group
  const std::vector<uint32_t> got = Sequences(source, s);
  EXPECT_GT(got.size(), 1000u);
  EXPECT_EQ(got, Iota(static_cast<uint32_t>(got.size())));
}

// A full disk (a 256 KiB tmpfs in a private mount namespace; needs root) refuses the chunk that
// leaves no room for the file's end, which then fits in the space reserved: an indexed file.
TEST(McapTest, AFullDiskEndsTheFileWithItsSummary) {
  asparagus::testing::TempDir dir;
  const std::string small = dir.path() + "/small", copy = dir.path() + "/copy.mcap";
  ::mkdir(small.c_str(), 0755);
  const pid_t child = fork();
  if (child == 0) {
    if (unshare(CLONE_NEWNS) != 0 || mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
        mount("tmpfs", small.c_str(), "tmpfs", 0, "size=256k") != 0) {
      _exit(77);
    }
    const pid_t writer = fork();
    if (writer == 0) WriteForever(small + "/full.mcap", 0, "No space left on device");
    int s = 0;
    waitpid(writer, &s, 0);
    std::ifstream in(small + "/full.mcap", std::ios::binary);
    std::ofstream(copy, std::ios::binary) << in.rdbuf();
    _exit(WIFEXITED(s) ? WEXITSTATUS(s) : 99);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no private tmpfs (needs root)";
  ASSERT_EQ(WEXITSTATUS(status), 3) << "3: a write failed with 'No space left on device' and the file was closed";
  FileSource source(copy);
  EXPECT_GT(source.Size(), 200000u);
  const Summary s = ReadSummary(source);
  const std::vector<uint32_t> got = Sequences(source, s);
  EXPECT_GT(got.size(), 1000u);
  EXPECT_EQ(got, Iota(static_cast<uint32_t>(got.size())));
  EXPECT_EQ(s.statistics->message_count, got.size());
}

}  // namespace
}  // namespace asparagus::recording::mcap
