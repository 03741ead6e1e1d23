// libFuzzer target: a dataset's files as sim/dataset.h reads them (docs/DATASET_FORMAT.md). Bytes
// that start with the PNG signature are a frame's PNG, whose header CheckDataset reads; anything
// else is frames.csv. A ConfigError is the expected answer to a bad frames.csv.
#include <cstdint>
#include <string>
#include <string_view>

#include "common/config.h"
#include "fuzz/fuzz_support.h"
#include "sim/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.rfind("\x89PNG", 0) == 0) {
    asparagus::sim::ReadPngHeader(bytes);
    return 0;
  }
  try {
    asparagus::sim::ParseFramesCsv(bytes, "frames.csv");
  } catch (const asparagus::ConfigError& e) {
    asparagus::fuzz::Refused(e);
  }
  return 0;
}
