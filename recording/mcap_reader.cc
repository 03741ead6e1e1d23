// The readers of recording/mcap.h. Every length read from the file is checked against what is
// there before it is used or allocated.
#include <algorithm>
#include <cstdio>
#include <queue>

#include "recording/mcap.h"
#include "recording/mcap_records.h"

namespace asparagus::recording::mcap {

using namespace detail;

namespace {

constexpr uint64_t kFooterRecord = kRecordPrefix + kFooterContent;
constexpr uint64_t kDataEndRecord = kRecordPrefix + 4;

std::vector<uint8_t> ReadBytes(const ByteSource& source, uint64_t offset, uint64_t size) {
  std::vector<uint8_t> out(size);
  source.Read(offset, size, out.data());
  return out;
}

std::string Hex(const uint8_t* p, size_t n) {
  std::string s;
  char b[4];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%s%02x", i ? " " : "", p[i]);
    s += b;
  }
  return s;
}

// The magic and the Header record; returns the offset after it.
uint64_t ReadHead(const ByteSource& source, Summary* summary) {
  const uint64_t size = source.Size();
  if (size == 0) throw FormatError(0, "not an MCAP file: it is empty");
  const std::vector<uint8_t> magic = ReadBytes(source, 0, std::min<uint64_t>(size, sizeof kMagic));
  if (magic.size() < sizeof kMagic || std::memcmp(magic.data(), kMagic, sizeof kMagic) != 0) {
    throw FormatError(0, "not an MCAP file: it starts with " + Hex(magic.data(), magic.size()) +
                             ", not the MCAP magic 89 4d 43 41 50 30 0d 0a");
  }
  if (size < sizeof kMagic + kRecordPrefix) throw FormatError(sizeof kMagic, "truncated: the file ends before its Header record");
  const std::vector<uint8_t> prefix = ReadBytes(source, sizeof kMagic, kRecordPrefix);
  Decoder d(prefix.data(), prefix.size(), sizeof kMagic, "Header");
  const uint8_t op = d.U8();
  const uint64_t length = d.U64();
  if (op != kHeader) throw FormatError(sizeof kMagic, "the first record is a " + OpName(op) + " record, not the Header");
  if (length > size - sizeof kMagic - kRecordPrefix) {
    throw FormatError(sizeof kMagic, "truncated: the Header record of " + std::to_string(length) + " bytes runs past the end of the file");
  }
  const std::vector<uint8_t> content = ReadBytes(source, sizeof kMagic + kRecordPrefix, length);
  Decoder h(content.data(), content.size(), sizeof kMagic + kRecordPrefix, "Header");
  summary->profile = h.String("profile");
  summary->library = h.String("library");
  return sizeof kMagic + kRecordPrefix + length;
}

void AddSchema(Summary* s, const Schema& schema, uint64_t offset) {
  auto [it, added] = s->schemas.emplace(schema.id, schema);
  if (!added && (it->second.name != schema.name || it->second.data != schema.data)) {
    throw FormatError(offset, "two different Schema records with id " + std::to_string(schema.id));
  }
}

void AddChannel(Summary* s, const Channel& channel, uint64_t offset) {
  if (channel.schema_id != 0 && !s->schemas.count(channel.schema_id)) {
    throw FormatError(offset, "Channel " + std::to_string(channel.id) + " (" + channel.topic + ") names schema " +
                                  std::to_string(channel.schema_id) + ", which no earlier Schema record defines");
  }
  auto [it, added] = s->channels.emplace(channel.id, channel);
  if (!added && (it->second.topic != channel.topic || it->second.schema_id != channel.schema_id)) {
    throw FormatError(offset, "two different Channel records with id " + std::to_string(channel.id));
  }
}

void CheckChannel(const Summary& s, uint16_t channel, uint64_t chunk_offset) {
  if (!s.channels.count(channel)) {
    throw FormatError(chunk_offset, "chunk holds a message on channel " + std::to_string(channel) +
                                        ", which no Channel record defines");
  }
}

void CheckChunkIndex(const ChunkIndex& c, uint64_t record_offset, uint64_t data_begin, uint64_t data_end) {
  if (c.chunk_start_offset < data_begin || c.chunk_length < kRecordPrefix || c.chunk_start_offset > data_end ||
      c.chunk_length > data_end - c.chunk_start_offset) {
    throw FormatError(record_offset, "Chunk Index points at bytes " + std::to_string(c.chunk_start_offset) + " + " +
                                         std::to_string(c.chunk_length) + ", outside the data section (" +
                                         std::to_string(data_begin) + " to " + std::to_string(data_end) + ")");
  }
}

}  // namespace

Summary ReadSummary(const ByteSource& source, const ReadLimits& limits) {
  Summary summary;
  const uint64_t data_begin = ReadHead(source, &summary);
  const uint64_t size = source.Size();
  if (size < data_begin + kFooterRecord + sizeof kMagic) {
    throw FormatError(size, "truncated: the file ends before a Footer and the closing magic (an interrupted recording "
                            "keeps its complete chunks: recover it)");
  }
  const uint64_t footer_at = size - sizeof kMagic - kFooterRecord;
  const std::vector<uint8_t> end = ReadBytes(source, footer_at, kFooterRecord + sizeof kMagic);
  if (std::memcmp(end.data() + kFooterRecord, kMagic, sizeof kMagic) != 0) {
    throw FormatError(size - sizeof kMagic, "no closing MCAP magic: the file is truncated (an interrupted recording "
                                            "keeps its complete chunks: recover it) or not MCAP");
  }
  Decoder f(end.data(), kFooterRecord, footer_at, "Footer");
  const uint8_t op = f.U8();
  const uint64_t length = f.U64();
  if (op != kFooter || length != kFooterContent) {
    throw FormatError(footer_at, "expected the Footer record before the closing magic, found a " + OpName(op) +
                                     " record of " + std::to_string(length) + " bytes");
  }
  const uint64_t summary_start = f.U64();
  const uint64_t summary_offset_start = f.U64();
  const uint32_t summary_crc = f.U32();
  if (summary_start == 0) {
    throw FormatError(footer_at, "the file has no summary section (not indexed): recover it to read its chunks");
  }
  if (summary_start < data_begin + kDataEndRecord || summary_start > footer_at ||
      (summary_offset_start != 0 && (summary_offset_start < summary_start || summary_offset_start > footer_at))) {
    throw FormatError(footer_at, "the Footer's summary_start " + std::to_string(summary_start) + " or summary_offset_start " +
                                     std::to_string(summary_offset_start) + " lies outside the file's summary area");
  }
  if (footer_at - summary_start > limits.max_chunk_bytes) {
    throw FormatError(summary_start, "summary of " + std::to_string(footer_at - summary_start) +
                                         " bytes is larger than this reader's limit");
  }
  // The summary, the summary offsets and the Footer up to its CRC: what summary_crc covers.
  std::vector<uint8_t> bytes = ReadBytes(source, summary_start, footer_at - summary_start);
  if (summary_crc != 0) {
    uint32_t crc = Crc32(0, bytes.data(), bytes.size());
    crc = Crc32(crc, end.data(), kRecordPrefix + 16);
    if (crc != summary_crc) {
      char text[96];
      std::snprintf(text, sizeof text, "summary CRC mismatch: computed %08x, the Footer says %08x", crc, summary_crc);
      throw FormatError(summary_start, text);
    }
  }
  const uint64_t records_end = summary_offset_start != 0 ? summary_offset_start : footer_at;
  const uint64_t data_end = summary_start - kDataEndRecord;
  ForEachRecord(bytes.data(), records_end - summary_start, summary_start, "summary", [&](const RecordView& r) {
    switch (r.op) {
      case kSchema: AddSchema(&summary, DecodeSchema(r), r.offset); break;
      case kChannel: AddChannel(&summary, DecodeChannel(r), r.offset); break;
      case kStatistics: summary.statistics = DecodeStatistics(r); break;
      case kChunkIndex: {
        ChunkIndex c = DecodeChunkIndex(r);
        CheckChunkIndex(c, r.offset, data_begin, data_end);
        summary.chunks.push_back(std::move(c));
        break;
      }
      default: break;  // attachment and metadata indexes: not used here
    }
  });
  std::sort(summary.chunks.begin(), summary.chunks.end(),
            [](const ChunkIndex& a, const ChunkIndex& b) { return a.chunk_start_offset < b.chunk_start_offset; });
  return summary;
}

namespace {

// Reads one top-level record at `offset` for RecoverSummary; returns false (with *stopped) when the
// file ends inside it. Only the records it needs are read whole.
bool NextRecord(const ByteSource& source, uint64_t offset, const ReadLimits& limits, std::vector<uint8_t>& content,
                RecordView* r, std::optional<FormatError>* stopped) {
  const uint64_t size = source.Size();
  if (size - offset < kRecordPrefix) {
    stopped->emplace(offset, "truncated: the file ends inside a record's opcode and length (" +
                                 std::to_string(size - offset) + " bytes left)");
    return false;
  }
  const std::vector<uint8_t> prefix = ReadBytes(source, offset, kRecordPrefix);
  Decoder d(prefix.data(), prefix.size(), offset, "record");
  r->op = d.U8();
  r->length = d.U64();
  r->offset = offset;
  if (r->length > size - offset - kRecordPrefix) {
    stopped->emplace(offset, "truncated: the " + OpName(r->op) + " record of " + std::to_string(r->length) +
                                 " bytes runs past the end of the file (" + std::to_string(size - offset - kRecordPrefix) +
                                 " bytes left)");
    return false;
  }
  const bool needed = r->op == kSchema || r->op == kChannel || r->op == kChunk || r->op == kMessage;
  if (needed) {
    if (r->length > limits.max_chunk_bytes + 1024) {
      stopped->emplace(offset, OpName(r->op) + " record of " + std::to_string(r->length) +
                                   " bytes is larger than this reader's limit");
      return false;
    }
    content = ReadBytes(source, offset + kRecordPrefix, r->length);
    r->content = content.data();
  }
  return true;
}

// A complete chunk's index entry (after checking it decompresses and its records parse); its
// Schema and Channel records join the summary.
ChunkIndex IndexChunk(const RecordView& r, const ReadLimits& limits, Summary* summary, std::vector<uint8_t>& records) {
  const ChunkHeader h = DecodeChunkHeader(r);
  DecompressChunk(r, h, limits, records);
  ChunkIndex c;
  c.message_start_time_ns = h.message_start_time_ns;
  c.message_end_time_ns = h.message_end_time_ns;
  c.chunk_start_offset = r.offset;
  c.chunk_length = kRecordPrefix + r.length;
  c.compression = h.compression;
  c.compressed_size = h.records_size;
  c.uncompressed_size = h.uncompressed_size;
  ForEachRecord(records.data(), records.size(), r.offset, "chunk", [&](const RecordView& inner) {
    // Offsets inside a compressed chunk are not file offsets: errors name the chunk's.
    RecordView at_chunk = inner;
    at_chunk.offset = r.offset;
    if (inner.op == kSchema) AddSchema(summary, DecodeSchema(at_chunk), r.offset);
    if (inner.op == kChannel) AddChannel(summary, DecodeChannel(at_chunk), r.offset);
    if (inner.op == kMessage) CheckChannel(*summary, DecodeMessage(inner, r.offset).channel_id, r.offset);
  });
  return c;
}

}  // namespace

Summary RecoverSummary(const ByteSource& source, std::optional<FormatError>* stopped, const ReadLimits& limits) {
  Summary summary;
  stopped->reset();
  uint64_t offset = ReadHead(source, &summary);
  std::vector<uint8_t> content, records;
  RecordView r;
  while (true) {
    if (offset == source.Size()) {
      stopped->emplace(offset, "truncated: the file ends after a complete record, without Data End and Footer");
      break;
    }
    if (!NextRecord(source, offset, limits, content, &r, stopped)) break;
    try {
      if (r.op == kSchema) AddSchema(&summary, DecodeSchema(r), r.offset);
      if (r.op == kChannel) AddChannel(&summary, DecodeChannel(r), r.offset);
      if (r.op == kChunk) summary.chunks.push_back(IndexChunk(r, limits, &summary, records));
      if (r.op == kMessage) throw FormatError(r.offset, "message record outside a chunk (only chunked files are read)");
    } catch (const FormatError& e) {
      *stopped = e;
      break;
    }
    if (r.op == kDataEnd || r.op == kFooter) break;  // complete: the summary that follows is not needed
    offset += kRecordPrefix + r.length;
  }
  return summary;
}

namespace {

// A chunk's messages that the query wants, in log-time order, over its uncompressed records.
struct LoadedChunk {
  std::vector<uint8_t> records;
  std::vector<Message> messages;
  size_t next = 0;
};

std::unique_ptr<LoadedChunk> LoadChunk(const ByteSource& source, const Summary& summary, const ChunkIndex& index,
                                       const MessageQuery& query, const ReadLimits& limits) {
  if (index.chunk_length > limits.max_chunk_bytes + 1024) {
    throw FormatError(index.chunk_start_offset, "chunk record of " + std::to_string(index.chunk_length) +
                                                    " bytes is larger than this reader's limit");
  }
  const std::vector<uint8_t> bytes = ReadBytes(source, index.chunk_start_offset, index.chunk_length);
  Decoder d(bytes.data(), bytes.size(), index.chunk_start_offset, "Chunk");
  RecordView r;
  r.op = d.U8();
  r.length = d.U64();
  r.offset = index.chunk_start_offset;
  r.content = bytes.data() + kRecordPrefix;
  if (r.op != kChunk || r.length != index.chunk_length - kRecordPrefix) {
    throw FormatError(r.offset, "the Chunk Index points at a " + OpName(r.op) + " record of " + std::to_string(r.length) +
                                    " bytes, not at a Chunk of " + std::to_string(index.chunk_length - kRecordPrefix));
  }
  auto chunk = std::make_unique<LoadedChunk>();
  DecompressChunk(r, DecodeChunkHeader(r), limits, chunk->records);
  ForEachRecord(chunk->records.data(), chunk->records.size(), r.offset, "chunk", [&](const RecordView& inner) {
    if (inner.op != kMessage) return;
    const Message msg = DecodeMessage(inner, r.offset);
    CheckChannel(summary, msg.channel_id, r.offset);
    if (msg.log_time_ns < query.start_time_ns || msg.log_time_ns > query.end_time_ns) return;
    if (!query.channels.empty() && !query.channels.count(msg.channel_id)) return;
    chunk->messages.push_back(msg);
  });
  std::stable_sort(chunk->messages.begin(), chunk->messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time_ns < b.log_time_ns; });
  return chunk;
}

bool ChunkWanted(const ChunkIndex& c, const MessageQuery& q) {
  if (c.message_end_time_ns < q.start_time_ns || c.message_start_time_ns > q.end_time_ns) return false;
  if (q.channels.empty() || c.message_index_offsets.empty()) return true;
  for (uint16_t channel : q.channels) {
    if (c.message_index_offsets.count(channel)) return true;
  }
  return false;
}

}  // namespace

void ReadMessages(const ByteSource& source, const Summary& summary, const MessageQuery& query,
                  const std::function<bool(const Message&)>& visit, const ReadLimits& limits) {
  std::vector<const ChunkIndex*> chunks;
  for (const ChunkIndex& c : summary.chunks) {
    if (ChunkWanted(c, query)) chunks.push_back(&c);
  }
  std::stable_sort(chunks.begin(), chunks.end(), [](const ChunkIndex* a, const ChunkIndex* b) {
    return a->message_start_time_ns < b->message_start_time_ns;
  });
  // Chunks may overlap in time: every chunk that starts before the earliest pending message is
  // loaded before that message goes out. Ties go to the chunk loaded first (file order).
  std::vector<std::unique_ptr<LoadedChunk>> loaded;
  auto later = [&](size_t a, size_t b) {
    const Message& x = loaded[a]->messages[loaded[a]->next];
    const Message& y = loaded[b]->messages[loaded[b]->next];
    return x.log_time_ns != y.log_time_ns ? x.log_time_ns > y.log_time_ns : a > b;
  };
  std::priority_queue<size_t, std::vector<size_t>, decltype(later)> pending(later);
  size_t next_chunk = 0;
  while (true) {
    while (next_chunk < chunks.size() &&
           (pending.empty() ||
            chunks[next_chunk]->message_start_time_ns <= loaded[pending.top()]->messages[loaded[pending.top()]->next].log_time_ns)) {
      loaded.push_back(LoadChunk(source, summary, *chunks[next_chunk++], query, limits));
      if (!loaded.back()->messages.empty()) pending.push(loaded.size() - 1);
    }
    if (pending.empty()) return;
    const size_t i = pending.top();
    pending.pop();
    LoadedChunk& c = *loaded[i];
    if (!visit(c.messages[c.next])) return;
    if (++c.next < c.messages.size()) {
      pending.push(i);
    } else {
      loaded[i].reset();  // done: free its records
    }
  }
}

}  // namespace asparagus::recording::mcap
