// libFuzzer target: every topic's samples as its subscribers receive them (message_decoding.h).
// The first byte chooses the topic (common/topics.h's order, modulo their count), the rest is the
// sample's CDR bytes with their encapsulation header.
#include <cstdint>

#include "fuzz/message_decoding.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  asparagus::fuzz::ReceiveSample(data[0], data + 1, size - 1);
  return 0;
}
