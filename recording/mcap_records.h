// Internal to recording/mcap*.cc: the record encoding of the MCAP specification (little-endian
// integers, uint32-length strings and maps, opcode + uint64 length + content), a bounds-checked
// reader of it, CRC32 and the chunk codecs.
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "recording/mcap.h"

namespace asparagus::recording::mcap::detail {

inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr size_t kRecordPrefix = 1 + 8;  // opcode, content length

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};
inline constexpr size_t kFooterContent = 8 + 8 + 4;
inline constexpr size_t kMessageHeader = 2 + 4 + 8 + 8;  // channel, sequence, log and publish times

std::string OpName(uint8_t op);

// CRC-32 (IEEE, as zlib) of `size` bytes continuing `crc`; Combine as zlib's crc32_combine.
uint32_t Crc32(uint32_t crc, const uint8_t* data, size_t size);
uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b);

// Appends the encoding to a byte vector.
class Encoder {
 public:
  explicit Encoder(std::vector<uint8_t>& out) : out_(out) {}
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) { Int(v, 2); }
  void U32(uint32_t v) { Int(v, 4); }
  void U64(uint64_t v) { Int(v, 8); }
  void Bytes(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    out_.insert(out_.end(), p, p + size);
  }
  void String(const std::string& s) {
    U32(static_cast<uint32_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  void StringMap(const std::map<std::string, std::string>& m);
  void U16U64Map(const std::map<uint16_t, uint64_t>& m);
  // A record's field, as Decoder::Field reads it (one field list serves both: RecordFields).
  void Field(uint16_t v, const char*) { U16(v); }
  void Field(uint32_t v, const char*) { U32(v); }
  void Field(uint64_t v, const char*) { U64(v); }
  void Field(const std::string& v, const char*) { String(v); }
  void Field(const std::map<std::string, std::string>& v, const char*) { StringMap(v); }
  void Field(const std::map<uint16_t, uint64_t>& v, const char*) { U16U64Map(v); }
  // Starts a record; returns the position of its length, which EndRecord fills in.
  size_t BeginRecord(uint8_t op) {
    U8(op);
    const size_t at = out_.size();
    U64(0);
    return at;
  }
  void EndRecord(size_t length_at) { Put64(out_.data() + length_at, out_.size() - length_at - 8); }
  static void Put64(uint8_t* p, uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
  }
  static void Put32(uint8_t* p, uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
  }

 private:
  void Int(uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t>& out_;
};

// Reads the encoding from bytes that start at `offset` in the file; anything that would read past
// the end throws FormatError naming the offset and `what` is being read.
class Decoder {
 public:
  Decoder(const uint8_t* data, uint64_t size, uint64_t offset, std::string what)
      : data_(data), size_(size), offset_(offset), what_(std::move(what)) {}
  uint8_t U8() { return static_cast<uint8_t>(Int(1, "uint8")); }
  uint16_t U16() { return static_cast<uint16_t>(Int(2, "uint16")); }
  uint32_t U32() { return static_cast<uint32_t>(Int(4, "uint32")); }
  uint64_t U64() { return Int(8, "uint64"); }
  // `size` bytes; the pointer stays valid as long as the decoded bytes.
  const uint8_t* Take(uint64_t size, const char* field);
  std::string String(const char* field);
  std::string Bytes32(const char* field);  // uint32 length-prefixed
  std::map<std::string, std::string> StringMap(const char* field);
  std::map<uint16_t, uint64_t> U16U64Map(const char* field);
  void Field(uint16_t& v, const char*) { v = U16(); }
  void Field(uint32_t& v, const char*) { v = U32(); }
  void Field(uint64_t& v, const char*) { v = U64(); }
  void Field(std::string& v, const char* field) { v = String(field); }
  void Field(std::map<std::string, std::string>& v, const char* field) { v = StringMap(field); }
  void Field(std::map<uint16_t, uint64_t>& v, const char* field) { v = U16U64Map(field); }
  uint64_t remaining() const { return size_ - pos_; }
  uint64_t offset() const { return offset_ + pos_; }  // in the file
  [[noreturn]] void Fail(const std::string& reason) const;

 private:
  uint64_t Int(int bytes, const char* field);
  const uint8_t* data_;
  uint64_t size_;
  uint64_t offset_;
  std::string what_;
  uint64_t pos_ = 0;
};

// One record inside a buffer.
struct RecordView {
  uint8_t op = 0;
  uint64_t offset = 0;  // of the opcode, in the file
  const uint8_t* content = nullptr;
  uint64_t length = 0;
};

// Calls `fn` for each record of `size` bytes at `data` (file offset `offset`); a record that runs
// past the end throws FormatError (`where` names the buffer: "chunk", "summary").
template <class Fn>
void ForEachRecord(const uint8_t* data, uint64_t size, uint64_t offset, const char* where, Fn&& fn) {
  uint64_t pos = 0;
  while (pos < size) {
    Decoder d(data + pos, size - pos, offset + pos, std::string("record in the ") + where);
    RecordView r;
    r.op = d.U8();
    r.length = d.U64();
    r.offset = offset + pos;
    if (r.length > d.remaining()) {
      d.Fail(OpName(r.op) + " record of " + std::to_string(r.length) + " bytes runs past the end of the " + where +
             " (" + std::to_string(d.remaining()) + " bytes left)");
    }
    r.content = data + pos + kRecordPrefix;
    fn(r);
    pos += kRecordPrefix + r.length;
  }
}

// Record contents.
Schema DecodeSchema(const RecordView& r);
Channel DecodeChannel(const RecordView& r);
ChunkIndex DecodeChunkIndex(const RecordView& r);
Statistics DecodeStatistics(const RecordView& r);
// A Message record inside the chunk at `chunk_offset` (errors name the chunk: offsets inside a
// compressed chunk are not file offsets); its data points into the record.
Message DecodeMessage(const RecordView& r, uint64_t chunk_offset);
void EncodeSchema(const Schema& s, std::vector<uint8_t>& out);
void EncodeChannel(const Channel& c, std::vector<uint8_t>& out);
void EncodeChunkIndex(const ChunkIndex& c, std::vector<uint8_t>& out);
void EncodeStatistics(const Statistics& s, std::vector<uint8_t>& out);

// The chunk's fields before its records.
struct ChunkHeader {
  uint64_t message_start_time_ns = 0;
  uint64_t message_end_time_ns = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  uint64_t records_size = 0;
  const uint8_t* records = nullptr;
  uint64_t records_offset = 0;  // in the file
};
ChunkHeader DecodeChunkHeader(const RecordView& r);
// The chunk's records uncompressed (into `out`) and checked against its size and CRC.
void DecompressChunk(const RecordView& r, const ChunkHeader& h, const ReadLimits& limits, std::vector<uint8_t>& out);

}  // namespace asparagus::recording::mcap::detail
