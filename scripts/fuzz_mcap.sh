#!/usr/bin/env bash
# Fuzzes the MCAP readers (recording/fuzz/mcap_fuzzer.cc) with libFuzzer and AddressSanitizer for
# SECONDS (default 60), starting from the recordings of recording_test's kind in a seed folder.
# Needs Debian's clang (apt-get install clang); not part of the build or CI.
#   bash scripts/fuzz_mcap.sh [SECONDS]
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
seconds=${1:-60}
command -v clang++ >/dev/null || { echo "fuzz_mcap: needs clang++ (apt-get install clang)" >&2; exit 2; }
out="$build/fuzz"
mkdir -p "$out/corpus"
clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I"$top" \
  "$top/recording/fuzz/mcap_fuzzer.cc" "$top"/recording/mcap_{records,writer,reader}.cc \
  -llz4 -lzstd -lz -o "$out/mcap_fuzzer"
# Seeds: small valid files in each compression, written by the writer itself.
if [ -z "$(ls -A "$out/corpus")" ]; then
  cat > "$out/seed.cc" <<'SEED'
#include <fstream>
#include "recording/mcap.h"
using namespace asparagus::recording::mcap;
struct Sink : ByteSink {
  std::string bytes;
  void Write(const uint8_t* d, size_t n) override { bytes.append(reinterpret_cast<const char*>(d), n); }
  void Truncate(uint64_t n) override { bytes.resize(n); }
};
int main(int, char** argv) {
  for (Compression c : {Compression::kNone, Compression::kLz4, Compression::kZstd}) {
    Sink sink;
    WriterOptions o;
    o.compression = c;
    o.chunk_size_bytes = 300;
    Writer w(sink, o);
    const uint16_t s = w.AddSchema("a::T", "omgidl", "module a { struct T { uint8 x; }; };");
    const uint16_t ch = w.AddChannel(s, "rt/t", "cdr", {{"k", "v"}});
    for (uint8_t i = 0; i < 20; ++i) {
      const uint8_t data[8] = {0, 1, 0, 0, i, i, i, i};
      w.Write(Message{ch, i, 1000u + i, 1000u + i, data, sizeof data});
    }
    w.Close();
    std::ofstream(std::string(argv[1]) + "/seed_" + CompressionOption(c) + ".mcap", std::ios::binary) << sink.bytes;
  }
}
SEED
  clang++ -std=c++17 -O1 -I"$top" "$out/seed.cc" "$top"/recording/mcap_{records,writer,reader}.cc -llz4 -lzstd -lz \
    -o "$out/seed"
  "$out/seed" "$out/corpus"
fi
"$out/mcap_fuzzer" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 "$out/corpus"
