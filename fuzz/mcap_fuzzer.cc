// libFuzzer target: recording/mcap.h's readers on arbitrary bytes, as replay reads a file (the
// summary through the footer, or rebuilt from the start), then every message. A FormatError is
// the expected answer to bad bytes; anything else (a crash, a sanitizer report, another exception)
// is a bug. Built and run by scripts/fuzz.sh (README.md here).
#include <cstdint>
#include <optional>

#include "recording/mcap.h"

using namespace asparagus::recording::mcap;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const MemorySource source(data, size);
  ReadLimits limits;
  limits.max_chunk_bytes = 64 << 20;  // the fuzzer's memory limit, not the format's
  auto visit_all = [](const Message& m) { return m.size < SIZE_MAX; };
  try {
    const Summary s = ReadSummary(source, limits);
    ReadMessages(source, s, {}, visit_all, limits);
  } catch (const FormatError&) {
  }
  try {
    std::optional<FormatError> stopped;
    const Summary s = RecoverSummary(source, &stopped, limits);
    ReadMessages(source, s, {}, visit_all, limits);
  } catch (const FormatError&) {
  }
  return 0;
}
