// libFuzzer target: a ground tile's CDR bytes as fusion_node receives them (message_decoding.h):
// decoded, converted, checked by the tile synchroniser, then fused alone (a degraded instant).
#include <cstdint>

#include "common/topics.h"
#include "fuzz/message_decoding.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const int topic = asparagus::fuzz::TopicIndex(asparagus::topics::GroundTiles::kName);
  asparagus::fuzz::ReceiveSample(topic, data, size);
  return 0;
}
