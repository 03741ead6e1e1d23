#include "recording/mcap_records.h"

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <memory>

namespace asparagus::recording::mcap {

const char* CompressionOption(Compression c) {
  switch (c) {
    case Compression::kNone: return "none";
    case Compression::kLz4: return "lz4";
    case Compression::kZstd: return "zstd";
  }
  return "none";
}

std::optional<Compression> ParseCompression(const std::string& option) {
  for (Compression c : {Compression::kNone, Compression::kLz4, Compression::kZstd}) {
    if (option == CompressionOption(c)) return c;
  }
  return std::nullopt;
}

FormatError::FormatError(uint64_t offset, const std::string& reason)
    : std::runtime_error("offset " + std::to_string(offset) + ": " + reason), offset_(offset), reason_(reason) {}

void MemorySource::Read(uint64_t offset, size_t size, uint8_t* out) const {
  if (offset > size_ || size > size_ - offset) throw std::out_of_range("MemorySource::Read past the end");
  if (size > 0) std::memcpy(out, data_ + offset, size);  // out may be null for none (an empty record)
}

namespace detail {

std::string OpName(uint8_t op) {
  static const char* const kNames[] = {"Header", "Footer", "Schema", "Channel", "Message",
                                       "Chunk", "Message Index", "Chunk Index", "Attachment", "Attachment Index",
                                       "Statistics", "Metadata", "Metadata Index", "Summary Offset", "Data End"};
  if (op >= kHeader && op <= kDataEnd) return kNames[op - 1];
  char text[32];
  std::snprintf(text, sizeof text, "opcode 0x%02x", op);
  return text;
}

uint32_t Crc32(uint32_t crc, const uint8_t* data, size_t size) {
  // zlib takes uInt lengths: feed large buffers in pieces.
  while (size > 0) {
    const uInt n = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = static_cast<uint32_t>(crc32(crc, data, n));
    data += n;
    size -= n;
  }
  return crc;
}

uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b) {
  return static_cast<uint32_t>(crc32_combine64(crc_a, crc_b, static_cast<z_off64_t>(size_b)));
}

void Encoder::StringMap(const std::map<std::string, std::string>& m) {
  const size_t at = out_.size();
  U32(0);
  for (const auto& [k, v] : m) {
    String(k);
    String(v);
  }
  Put32(out_.data() + at, static_cast<uint32_t>(out_.size() - at - 4));
}

void Encoder::U16U64Map(const std::map<uint16_t, uint64_t>& m) {
  U32(static_cast<uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    U16(k);
    U64(v);
  }
}

void Decoder::Fail(const std::string& reason) const { throw FormatError(offset(), reason); }

uint64_t Decoder::Int(int bytes, const char* field) {
  if (remaining() < static_cast<uint64_t>(bytes)) {
    Fail(what_ + ": " + field + " needs " + std::to_string(bytes) + " bytes, " + std::to_string(remaining()) +
         " left");
  }
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(data_[pos_ + i]) << (8 * i);
  pos_ += bytes;
  return v;
}

const uint8_t* Decoder::Take(uint64_t size, const char* field) {
  if (size > remaining()) {
    Fail(what_ + ": " + field + " of " + std::to_string(size) + " bytes runs past its end (" +
         std::to_string(remaining()) + " bytes left)");
  }
  const uint8_t* p = data_ + pos_;
  pos_ += size;
  return p;
}

std::string Decoder::String(const char* field) {
  const uint32_t size = U32();
  return std::string(reinterpret_cast<const char*>(Take(size, field)), size);
}

std::string Decoder::Bytes32(const char* field) { return String(field); }

std::map<std::string, std::string> Decoder::StringMap(const char* field) {
  const uint32_t size = U32();
  Decoder inner(Take(size, field), size, offset() - size, what_ + " " + field);
  std::map<std::string, std::string> m;
  while (inner.remaining() > 0) {
    std::string k = inner.String("key");
    m[k] = inner.String("value");
  }
  return m;
}

std::map<uint16_t, uint64_t> Decoder::U16U64Map(const char* field) {
  const uint32_t size = U32();
  Decoder inner(Take(size, field), size, offset() - size, what_ + " " + field);
  std::map<uint16_t, uint64_t> m;
  while (inner.remaining() > 0) {
    const uint16_t k = inner.U16();
    m[k] = inner.U64();
  }
  return m;
}

namespace {

// Each record's fields in the specification's order, for Encoder and Decoder alike (R is the
// record, const when encoding).
template <class Io, class R>
void SchemaFields(Io& io, R& s) {
  io.Field(s.id, "id");
  io.Field(s.name, "name");
  io.Field(s.encoding, "encoding");
  io.Field(s.data, "data");
}

template <class Io, class R>
void ChannelFields(Io& io, R& c) {
  io.Field(c.id, "id");
  io.Field(c.schema_id, "schema_id");
  io.Field(c.topic, "topic");
  io.Field(c.message_encoding, "message_encoding");
  io.Field(c.metadata, "metadata");
}

template <class Io, class R>
void ChunkIndexFields(Io& io, R& c) {
  io.Field(c.message_start_time_ns, "message_start_time");
  io.Field(c.message_end_time_ns, "message_end_time");
  io.Field(c.chunk_start_offset, "chunk_start_offset");
  io.Field(c.chunk_length, "chunk_length");
  io.Field(c.message_index_offsets, "message_index_offsets");
  io.Field(c.message_index_length, "message_index_length");
  io.Field(c.compression, "compression");
  io.Field(c.compressed_size, "compressed_size");
  io.Field(c.uncompressed_size, "uncompressed_size");
}

template <class Io, class R>
void StatisticsFields(Io& io, R& s) {
  io.Field(s.message_count, "message_count");
  io.Field(s.schema_count, "schema_count");
  io.Field(s.channel_count, "channel_count");
  io.Field(s.attachment_count, "attachment_count");
  io.Field(s.metadata_count, "metadata_count");
  io.Field(s.chunk_count, "chunk_count");
  io.Field(s.message_start_time_ns, "message_start_time");
  io.Field(s.message_end_time_ns, "message_end_time");
  io.Field(s.channel_message_counts, "channel_message_counts");
}

template <class R, class Fields>
R Decode(const RecordView& r, const char* what, Fields fields) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, what);
  R record;
  fields(d, record);
  return record;
}

template <class R, class Fields>
void Encode(uint8_t op, const R& record, std::vector<uint8_t>& out, Fields fields) {
  Encoder e(out);
  const size_t at = e.BeginRecord(op);
  fields(e, record);
  e.EndRecord(at);
}

}  // namespace

Schema DecodeSchema(const RecordView& r) {
  Schema s = Decode<Schema>(r, "Schema", SchemaFields<Decoder, Schema>);
  if (s.id == 0) throw FormatError(r.offset, "Schema record with id 0 (reserved for 'no schema')");
  return s;
}

Channel DecodeChannel(const RecordView& r) {
  return Decode<Channel>(r, "Channel", ChannelFields<Decoder, Channel>);
}

ChunkIndex DecodeChunkIndex(const RecordView& r) {
  return Decode<ChunkIndex>(r, "Chunk Index", ChunkIndexFields<Decoder, ChunkIndex>);
}

Statistics DecodeStatistics(const RecordView& r) {
  return Decode<Statistics>(r, "Statistics", StatisticsFields<Decoder, Statistics>);
}

Message DecodeMessage(const RecordView& r, uint64_t chunk_offset) {
  Decoder d(r.content, r.length, chunk_offset, "Message in a chunk");
  Message m;
  m.channel_id = d.U16();
  m.sequence = d.U32();
  m.log_time_ns = d.U64();
  m.publish_time_ns = d.U64();
  m.size = d.remaining();
  m.data = d.Take(m.size, "data");
  return m;
}

void EncodeSchema(const Schema& s, std::vector<uint8_t>& out) {
  Encode(kSchema, s, out, SchemaFields<Encoder, const Schema>);
}

void EncodeChannel(const Channel& c, std::vector<uint8_t>& out) {
  Encode(kChannel, c, out, ChannelFields<Encoder, const Channel>);
}

void EncodeChunkIndex(const ChunkIndex& c, std::vector<uint8_t>& out) {
  Encode(kChunkIndex, c, out, ChunkIndexFields<Encoder, const ChunkIndex>);
}

void EncodeStatistics(const Statistics& s, std::vector<uint8_t>& out) {
  Encode(kStatistics, s, out, StatisticsFields<Encoder, const Statistics>);
}

ChunkHeader DecodeChunkHeader(const RecordView& r) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, "Chunk");
  ChunkHeader h;
  h.message_start_time_ns = d.U64();
  h.message_end_time_ns = d.U64();
  h.uncompressed_size = d.U64();
  h.uncompressed_crc = d.U32();
  h.compression = d.String("compression");
  h.records_size = d.U64();
  h.records_offset = d.offset();
  h.records = d.Take(h.records_size, "records");
  return h;
}

namespace {

void DecompressLz4(const RecordView& r, const ChunkHeader& h, std::vector<uint8_t>& out) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) throw std::bad_alloc();
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(raw, LZ4F_freeDecompressionContext);
  size_t in_pos = 0, out_pos = 0;
  size_t hint = 1;
  while (in_pos < h.records_size && hint != 0) {
    size_t in_size = h.records_size - in_pos, out_size = out.size() - out_pos;
    hint = LZ4F_decompress(ctx.get(), out.data() + out_pos, &out_size, h.records + in_pos, &in_size, nullptr);
    if (LZ4F_isError(hint)) {
      throw FormatError(r.offset, std::string("lz4 chunk does not decompress: ") + LZ4F_getErrorName(hint));
    }
    in_pos += in_size;
    out_pos += out_size;
    if (in_size == 0 && out_size == 0) break;  // output full, more to come
  }
  if (hint != 0 || in_pos != h.records_size || out_pos != out.size()) {
    throw FormatError(r.offset, "lz4 chunk decompresses to other than its uncompressed_size of " +
                                    std::to_string(out.size()) + " bytes");
  }
}

void DecompressZstd(const RecordView& r, const ChunkHeader& h, std::vector<uint8_t>& out) {
  const size_t n = ZSTD_decompress(out.data(), out.size(), h.records, h.records_size);
  if (ZSTD_isError(n)) throw FormatError(r.offset, std::string("zstd chunk does not decompress: ") + ZSTD_getErrorName(n));
  if (n != out.size()) {
    throw FormatError(r.offset, "zstd chunk decompresses to " + std::to_string(n) + " bytes, not its uncompressed_size of " +
                                    std::to_string(out.size()));
  }
}

}  // namespace

void DecompressChunk(const RecordView& r, const ChunkHeader& h, const ReadLimits& limits, std::vector<uint8_t>& out) {
  if (h.uncompressed_size > limits.max_chunk_bytes) {
    throw FormatError(r.offset, "chunk of " + std::to_string(h.uncompressed_size) +
                                    " bytes uncompressed is larger than this reader's limit of " +
                                    std::to_string(limits.max_chunk_bytes));
  }
  if (h.compression.empty()) {
    if (h.records_size != h.uncompressed_size) {
      throw FormatError(r.offset, "uncompressed chunk holds " + std::to_string(h.records_size) +
                                      " bytes of records, its uncompressed_size says " + std::to_string(h.uncompressed_size));
    }
    out.assign(h.records, h.records + h.records_size);
  } else if (h.compression == "lz4" || h.compression == "zstd") {
    out.resize(h.uncompressed_size);
    if (h.compression == "lz4") DecompressLz4(r, h, out);
    else DecompressZstd(r, h, out);
  } else {
    throw FormatError(r.offset, "chunk compression '" + h.compression + "' is not supported (none, lz4, zstd)");
  }
  if (h.uncompressed_crc != 0) {
    const uint32_t crc = Crc32(0, out.data(), out.size());
    if (crc != h.uncompressed_crc) {
      char text[96];
      std::snprintf(text, sizeof text, "chunk CRC mismatch: the records' CRC32 is %08x, the chunk says %08x", crc,
                    h.uncompressed_crc);
      throw FormatError(r.offset, text);
    }
  }
}

}  // namespace detail
}  // namespace asparagus::recording::mcap
