// MCAP, the robotics log format (spec: foxglove/mcap website/docs/spec/index.md): our writer and
// readers for recordings. Pure: bytes go to a ByteSink and come from a ByteSource (files in
// recording/file_io.h, bytes in memory in MemorySource), so a fuzzer can feed the readers anything.
//
// What the writer writes: magic, Header, then for each schema and channel its record at once, and
// messages in Chunks (none, lz4 or zstd; CRC of the uncompressed records) each followed by one
// Message Index per channel; at Close, Data End (CRC of the data section), the summary (schemas,
// channels, statistics, chunk indexes), Summary Offsets, Footer (summary CRC), magic. Every write
// is one whole record group, so a file cut short at any point is readable up to its last complete
// chunk (RecoverSummary; the ecosystem's stream readers too).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace asparagus::recording::mcap {

enum class Compression { kNone, kLz4, kZstd };
// The command option's name ("none", "lz4", "zstd") and back (nullopt for anything else).
const char* CompressionOption(Compression c);
std::optional<Compression> ParseCompression(const std::string& option);

struct Schema {
  uint16_t id = 0;  // from 1
  std::string name;
  std::string encoding;  // "omgidl" for ours
  std::string data;
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;  // "cdr" for ours
  std::map<std::string, std::string> metadata;
};

// One message. `data` is the caller's when writing; when reading, the reader's, valid during the
// visit only.
struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;      // when it was recorded
  uint64_t publish_time_ns = 0;  // when it was published
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time_ns = 0;  // 0 with no message
  uint64_t message_end_time_ns = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

struct ChunkIndex {
  uint64_t message_start_time_ns = 0;
  uint64_t message_end_time_ns = 0;
  uint64_t chunk_start_offset = 0;  // of the Chunk record, from the start of the file
  uint64_t chunk_length = 0;        // of the whole record (opcode and length included)
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length = 0;
  std::string compression;  // "", "lz4" or "zstd"
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

// Where a writer's bytes go.
class ByteSink {
 public:
  virtual ~ByteSink() = default;
  // Appends `size` bytes; on failure throws std::runtime_error with the reason, having written any
  // part of them.
  virtual void Write(const uint8_t* data, size_t size) = 0;
  // Cuts the bytes written back to the first `size`; throws std::runtime_error on failure.
  virtual void Truncate(uint64_t size) = 0;
  // Makes sure `size` more bytes can be written after what is written (a file allocates them on
  // its disk); throws std::runtime_error when they cannot be. The writer reserves each record
  // group with the file's end behind it, so that a full disk refuses a chunk while the summary and
  // footer still fit.
  virtual void Reserve(uint64_t size) { (void)size; }
};

// Where a reader's bytes come from.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual uint64_t Size() const = 0;
  // Copies [offset, offset + size) to `out`; the readers keep it within Size().
  virtual void Read(uint64_t offset, size_t size, uint8_t* out) const = 0;
};

// Bytes in memory (not copied: they must outlive the source).
class MemorySource : public ByteSource {
 public:
  MemorySource(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  uint64_t Size() const override { return size_; }
  void Read(uint64_t offset, size_t size, uint8_t* out) const override;

 private:
  const uint8_t* data_;
  size_t size_;
};

// A file that is not MCAP, is cut short or is corrupt: the offset (bytes from the start of the
// file) of what is wrong and why. what() is "offset N: reason".
class FormatError : public std::runtime_error {
 public:
  FormatError(uint64_t offset, const std::string& reason);
  uint64_t offset() const { return offset_; }
  const std::string& reason() const { return reason_; }

 private:
  uint64_t offset_;
  std::string reason_;
};

struct WriterOptions {
  Compression compression = Compression::kZstd;
  // A chunk is written when its records (before compression) reach this many bytes: what a crash
  // loses at most, besides the messages of the last FlushChunk period.
  uint64_t chunk_size_bytes = 4 << 20;
  int zstd_level = 1;  // zstd's fastest level but negative ones
  std::string profile;  // Header profile; ours follows no well-known one (its schemas are omgidl)
  std::string library = "asparagus-perception recording/mcap";
};

class Writer {
 public:
  // Writes the magic and the Header to `sink`, which must outlive the writer.
  Writer(ByteSink& sink, WriterOptions options = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Registers a schema or a channel (ids from 1) and writes its record at once, before any chunk
  // holding its messages. `schema_id` is one returned by AddSchema, or 0 for none.
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata);
  // Adds a message (of a registered channel) to the open chunk, which is written when full.
  void Write(const Message& message);
  // Writes the open chunk now (nothing when it is empty).
  void FlushChunk();
  // Writes the open chunk, Data End, the summary, the summary offsets and the Footer. Nothing may be
  // written after.
  void Close();

  // Writes that fail (the sink throws) rethrow after cutting the sink back to the end of the last
  // complete record group, so the file holds only whole chunks; the writer then takes no more
  // messages, and Close() tries once to end the file there (summary and footer), in the space
  // reserved for it.
  bool failed() const { return failed_; }
  // Log time of the open chunk's first message; nullopt when the chunk is empty.
  std::optional<uint64_t> OpenChunkStart() const;
  // Bytes in the sink (complete records) and in the open chunk, before compression.
  uint64_t committed_bytes() const { return committed_; }
  uint64_t SizeEstimate() const;
  // Of what is written in complete chunks.
  const Statistics& statistics() const { return stats_; }

 private:
  // Writes a (then b) as one record group: reserves room for it and the file's end (unless it is
  // the end), cuts back on failure.
  void Commit(const std::vector<uint8_t>& a, const std::vector<uint8_t>* b, uint32_t crc_after, bool is_end);
  void WriteChunkAndIndexes();

  ByteSink& sink_;
  WriterOptions options_;
  size_t chunk_header_size_ = 0;
  uint64_t committed_ = 0;
  uint32_t data_crc_ = 0;  // of every committed byte
  uint64_t tail_bytes_ = 0;  // what Close would write now, about
  bool failed_ = false;
  bool closed_ = false;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  Statistics stats_;
  // The open chunk: header space, then its records; per channel (log time, offset in records).
  std::vector<uint8_t> chunk_;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_messages_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<uint8_t> compressed_, indexes_;
  struct Codec;
  std::unique_ptr<Codec> codec_;
};

// What a reader knows of a file before reading its messages.
struct Summary {
  std::string profile;
  std::string library;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::optional<Statistics> statistics;
  std::vector<ChunkIndex> chunks;  // in file order
};

struct ReadLimits {
  // Larger chunks (uncompressed) and summaries are refused rather than allocated.
  uint64_t max_chunk_bytes = uint64_t{1} << 30;
};

// The summary of a complete file, read through its Footer (magic, footer, summary CRC, every
// summary record checked). Throws FormatError.
Summary ReadSummary(const ByteSource& source, const ReadLimits& limits = {});

// The summary rebuilt from the records, read from the start: for a file whose end is missing (a
// recorder killed, a full disk). It covers the complete chunks up to the first record that is cut
// short or corrupt; `*stopped` receives that record's offset and reason, or nullopt when the data
// section was complete (Data End or Footer reached). Throws FormatError when the start is not MCAP.
Summary RecoverSummary(const ByteSource& source, std::optional<FormatError>* stopped, const ReadLimits& limits = {});

struct MessageQuery {
  std::set<uint16_t> channels;  // empty: every channel
  uint64_t start_time_ns = 0;   // log times in [start, end]
  uint64_t end_time_ns = UINT64_MAX;
};

// Visits the messages of the summary's chunks in log-time order (equal times in file order) until
// `visit` returns false. Each chunk is checked as it is read (record, size, compression, CRC of the
// records, every record inside); throws FormatError at the first bad one.
void ReadMessages(const ByteSource& source, const Summary& summary, const MessageQuery& query,
                  const std::function<bool(const Message&)>& visit, const ReadLimits& limits = {});

}  // namespace asparagus::recording::mcap
