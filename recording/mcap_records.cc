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

Schema DecodeSchema(const RecordView& r) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, "Schema");
  Schema s;
  s.id = d.U16();
  s.name = d.String("name");
  s.encoding = d.String("encoding");
  s.data = d.Bytes32("data");
  if (s.id == 0) throw FormatError(r.offset, "Schema record with id 0 (reserved for 'no schema')");
  return s;
}

Channel DecodeChannel(const RecordView& r) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, "Channel");
  Channel c;
  c.id = d.U16();
  c.schema_id = d.U16();
  c.topic = d.String("topic");
  c.message_encoding = d.String("message_encoding");
  c.metadata = d.StringMap("metadata");
  return c;
}

ChunkIndex DecodeChunkIndex(const RecordView& r) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, "Chunk Index");
  ChunkIndex c;
  c.message_start_time_ns = d.U64();
  c.message_end_time_ns = d.U64();
  c.chunk_start_offset = d.U64();
  c.chunk_length = d.U64();
  c.message_index_offsets = d.U16U64Map("message_index_offsets");
  c.message_index_length = d.U64();
  c.compression = d.String("compression");
  c.compressed_size = d.U64();
  c.uncompressed_size = d.U64();
  return c;
}

Statistics DecodeStatistics(const RecordView& r) {
  Decoder d(r.content, r.length, r.offset + kRecordPrefix, "Statistics");
  Statistics s;
  s.message_count = d.U64();
  s.schema_count = d.U16();
  s.channel_count = d.U32();
  s.attachment_count = d.U32();
  s.metadata_count = d.U32();
  s.chunk_count = d.U32();
  s.message_start_time_ns = d.U64();
  s.message_end_time_ns = d.U64();
  s.channel_message_counts = d.U16U64Map("channel_message_counts");
  return s;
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
  Encoder e(out);
  const size_t at = e.BeginRecord(kSchema);
  e.U16(s.id);
  e.String(s.name);
  e.String(s.encoding);
  e.String(s.data);
  e.EndRecord(at);
}

void EncodeChannel(const Channel& c, std::vector<uint8_t>& out) {
  Encoder e(out);
  const size_t at = e.BeginRecord(kChannel);
  e.U16(c.id);
  e.U16(c.schema_id);
  e.String(c.topic);
  e.String(c.message_encoding);
  e.StringMap(c.metadata);
  e.EndRecord(at);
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
