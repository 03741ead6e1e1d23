// Messages as a node receives them: CDR bytes decoded by the message type's PubSubType (as Fast
// DDS does before a reader's callback), then the node's converter and the checks its library
// makes (with the shipped configuration, deploy/config/). Shared by msg_fuzzer and
// ground_tile_fuzzer.
#pragma once

#include <cstddef>
#include <cstdint>

namespace asparagus::fuzz {

// The topics of common/topics.h in their order; `topic` is taken modulo their count.
int TopicCount();
const char* TopicName(int topic);
// The index of the topic of that name (common/topics.h), or -1.
int TopicIndex(const char* name);
// Decodes `bytes` as a sample of that topic and hands it on as its subscribers do. Expected
// refusals (a sample that does not decode, a converter's or a check's std::invalid_argument) are
// swallowed; anything else escapes, as it would in the node.
void ReceiveSample(int topic, const uint8_t* bytes, size_t size);

}  // namespace asparagus::fuzz
