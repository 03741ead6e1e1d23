// The writer of recording/mcap.h.
#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>

#include "recording/mcap.h"
#include "recording/mcap_records.h"

namespace asparagus::recording::mcap {

using namespace detail;

struct Writer::Codec {
  ZSTD_CCtx* zstd = nullptr;
  ~Codec() { ZSTD_freeCCtx(zstd); }
};

namespace {

// Beyond the records the file's end holds now: the next chunk's index and channel counts.
constexpr uint64_t kTailMargin = 4096;
// Data End, Statistics without its channel counts, four Summary Offsets, Footer, magic.
constexpr uint64_t kTailFixed = 13 + 55 + 4 * 26 + 29 + 8;

// The Chunk record's name: the option's, but empty for none.
const char* ChunkCompression(Compression c) { return c == Compression::kNone ? "" : CompressionOption(c); }

}  // namespace

Writer::Writer(ByteSink& sink, WriterOptions options) : sink_(sink), options_(std::move(options)), codec_(new Codec) {
  if (options_.compression == Compression::kZstd) {
    codec_->zstd = ZSTD_createCCtx();
    if (codec_->zstd == nullptr) throw std::bad_alloc();
  }
  // Chunk: opcode, length, start, end, uncompressed size, CRC, compression string, records length.
  chunk_header_size_ = kRecordPrefix + 8 + 8 + 8 + 4 + 4 + std::string(ChunkCompression(options_.compression)).size() + 8;
  chunk_.resize(chunk_header_size_);
  tail_bytes_ = kTailFixed;
  std::vector<uint8_t> head(kMagic, kMagic + sizeof kMagic);
  Encoder e(head);
  const size_t at = e.BeginRecord(kHeader);
  e.String(options_.profile);
  e.String(options_.library);
  e.EndRecord(at);
  Commit(head, nullptr, Crc32(0, head.data(), head.size()), false);
}

Writer::~Writer() = default;

void Writer::Commit(const std::vector<uint8_t>& a, const std::vector<uint8_t>* b, uint32_t crc_after, bool is_end) {
  if (failed_ || closed_) throw std::logic_error("mcap::Writer: written after it failed or was closed");
  const uint64_t size = a.size() + (b != nullptr ? b->size() : 0);
  try {
    // Room for these records and for the file's end after them (the end itself needs no more).
    if (!is_end) sink_.Reserve(size + tail_bytes_ + kTailMargin);
    sink_.Write(a.data(), a.size());
    if (b != nullptr && !b->empty()) sink_.Write(b->data(), b->size());
  } catch (...) {
    failed_ = true;
    try {
      sink_.Truncate(committed_);
    } catch (...) {
      // The first error is the one to report; the file then ends inside the failed record.
    }
    throw;
  }
  committed_ += size;
  data_crc_ = crc_after;
}

uint16_t Writer::AddSchema(const std::string& name, const std::string& encoding, const std::string& data) {
  Schema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  std::vector<uint8_t> record;
  EncodeSchema(s, record);
  Commit(record, nullptr, Crc32(data_crc_, record.data(), record.size()), false);
  schemas_.push_back(s);
  ++stats_.schema_count;
  tail_bytes_ += record.size();
  return s.id;
}

uint16_t Writer::AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata) {
  if (schema_id > schemas_.size()) throw std::invalid_argument("mcap::Writer: unknown schema id " + std::to_string(schema_id));
  Channel c{static_cast<uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding, metadata};
  std::vector<uint8_t> record;
  EncodeChannel(c, record);
  Commit(record, nullptr, Crc32(data_crc_, record.data(), record.size()), false);
  channels_.push_back(c);
  ++stats_.channel_count;
  tail_bytes_ += record.size() + 10;  // and its message count in the statistics
  return c.id;
}

void Writer::Write(const Message& m) {
  if (failed_ || closed_) throw std::logic_error("mcap::Writer: written after it failed or was closed");
  if (m.channel_id == 0 || m.channel_id > channels_.size()) {
    throw std::invalid_argument("mcap::Writer: unknown channel id " + std::to_string(m.channel_id));
  }
  if (chunk_messages_.empty()) chunk_start_ = chunk_end_ = m.log_time_ns;
  chunk_start_ = std::min(chunk_start_, m.log_time_ns);
  chunk_end_ = std::max(chunk_end_, m.log_time_ns);
  chunk_messages_[m.channel_id].emplace_back(m.log_time_ns, chunk_.size() - chunk_header_size_);
  Encoder e(chunk_);
  e.U8(kMessage);
  e.U64(kMessageHeader + m.size);
  e.U16(m.channel_id);
  e.U32(m.sequence);
  e.U64(m.log_time_ns);
  e.U64(m.publish_time_ns);
  e.Bytes(m.data, m.size);
  if (chunk_.size() - chunk_header_size_ >= options_.chunk_size_bytes) FlushChunk();
}

std::optional<uint64_t> Writer::OpenChunkStart() const {
  if (chunk_messages_.empty()) return std::nullopt;
  return chunk_start_;
}

uint64_t Writer::SizeEstimate() const { return committed_ + chunk_.size() - chunk_header_size_; }

void Writer::FlushChunk() {
  if (chunk_messages_.empty()) return;
  WriteChunkAndIndexes();
  chunk_.resize(chunk_header_size_);
  chunk_messages_.clear();
}

void Writer::WriteChunkAndIndexes() {
  const uint8_t* records = chunk_.data() + chunk_header_size_;
  const uint64_t records_size = chunk_.size() - chunk_header_size_;
  const uint32_t records_crc = Crc32(0, records, records_size);
  // The chunk record: compressed into compressed_ behind the header space, or chunk_ itself.
  std::vector<uint8_t>* record = &chunk_;
  uint64_t stored = records_size;
  if (options_.compression == Compression::kZstd) {
    compressed_.resize(chunk_header_size_ + ZSTD_compressBound(records_size));
    stored = ZSTD_compressCCtx(codec_->zstd, compressed_.data() + chunk_header_size_, compressed_.size() - chunk_header_size_,
                               records, records_size, options_.zstd_level);
    if (ZSTD_isError(stored)) throw std::runtime_error(std::string("zstd compression failed: ") + ZSTD_getErrorName(stored));
    record = &compressed_;
  } else if (options_.compression == Compression::kLz4) {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = records_size;
    compressed_.resize(chunk_header_size_ + LZ4F_compressFrameBound(records_size, &prefs));
    stored = LZ4F_compressFrame(compressed_.data() + chunk_header_size_, compressed_.size() - chunk_header_size_, records,
                                records_size, &prefs);
    if (LZ4F_isError(stored)) throw std::runtime_error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(stored));
    record = &compressed_;
  }
  record->resize(chunk_header_size_ + stored);
  {
    std::vector<uint8_t> head;
    Encoder e(head);
    e.U8(kChunk);
    e.U64(record->size() - kRecordPrefix);
    e.U64(chunk_start_);
    e.U64(chunk_end_);
    e.U64(records_size);
    e.U32(records_crc);
    e.String(ChunkCompression(options_.compression));
    e.U64(stored);
    std::copy(head.begin(), head.end(), record->begin());
  }
  ChunkIndex index;
  index.message_start_time_ns = chunk_start_;
  index.message_end_time_ns = chunk_end_;
  index.chunk_start_offset = committed_;
  index.chunk_length = record->size();
  index.compression = ChunkCompression(options_.compression);
  index.compressed_size = stored;
  index.uncompressed_size = records_size;
  indexes_.clear();
  Encoder e(indexes_);
  for (const auto& [channel, entries] : chunk_messages_) {
    index.message_index_offsets[channel] = committed_ + record->size() + indexes_.size();
    const size_t at = e.BeginRecord(kMessageIndex);
    e.U16(channel);
    e.U32(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [time, offset] : entries) {
      e.U64(time);
      e.U64(offset);
    }
    e.EndRecord(at);
  }
  index.message_index_length = indexes_.size();
  // Uncompressed, the records' CRC is reused for the data section's (they are its middle part).
  uint32_t crc = Crc32(data_crc_, record->data(), chunk_header_size_);
  crc = record == &chunk_ ? Crc32Combine(crc, records_crc, records_size)
                          : Crc32(crc, record->data() + chunk_header_size_, stored);
  crc = Crc32(crc, indexes_.data(), indexes_.size());
  Commit(*record, &indexes_, crc, false);
  chunk_indexes_.push_back(index);
  tail_bytes_ += kRecordPrefix + 8 * 4 + 4 + 10 * index.message_index_offsets.size() + 8 + 4 + index.compression.size() + 16;
  for (const auto& [channel, entries] : chunk_messages_) {
    stats_.channel_message_counts[channel] += entries.size();
    stats_.message_count += entries.size();
  }
  if (stats_.chunk_count == 0 || chunk_start_ < stats_.message_start_time_ns) stats_.message_start_time_ns = chunk_start_;
  stats_.message_end_time_ns = std::max(stats_.message_end_time_ns, chunk_end_);
  ++stats_.chunk_count;
}

void Writer::Close() {
  if (closed_) return;
  if (!failed_) FlushChunk();
  failed_ = false;  // one attempt to end the file after the last complete chunk
  std::vector<uint8_t> tail;
  Encoder e(tail);
  size_t at = e.BeginRecord(kDataEnd);
  e.U32(data_crc_);
  e.EndRecord(at);
  const uint64_t summary_start = committed_ + tail.size();
  std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> groups;  // opcode, start, length
  auto group = [&](uint8_t op, const auto& write_records) {
    const size_t begin = tail.size();
    write_records();
    if (tail.size() > begin) groups.emplace_back(op, committed_ + begin, tail.size() - begin);
  };
  group(kSchema, [&] {
    for (const Schema& s : schemas_) EncodeSchema(s, tail);
  });
  group(kChannel, [&] {
    for (const Channel& c : channels_) EncodeChannel(c, tail);
  });
  group(kStatistics, [&] { EncodeStatistics(stats_, tail); });
  group(kChunkIndex, [&] {
    for (const ChunkIndex& c : chunk_indexes_) EncodeChunkIndex(c, tail);
  });
  const uint64_t summary_offset_start = committed_ + tail.size();
  for (const auto& [op, start, length] : groups) {
    at = e.BeginRecord(kSummaryOffset);
    e.U8(op);
    e.U64(start);
    e.U64(length);
    e.EndRecord(at);
  }
  e.U8(kFooter);
  e.U64(kFooterContent);
  e.U64(summary_start);
  e.U64(summary_offset_start);
  const size_t summary_begin = summary_start - committed_;
  e.U32(Crc32(0, tail.data() + summary_begin, tail.size() - summary_begin));
  e.Bytes(kMagic, sizeof kMagic);
  Commit(tail, nullptr, data_crc_, /*is_end=*/true);
  closed_ = true;
}

}  // namespace asparagus::recording::mcap
