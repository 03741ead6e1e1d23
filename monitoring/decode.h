// The samples of the topics as their C++ types, from their serialized bytes (common/raw_dds.h), with
// the generated deserializers of idl/: one decoder per type, the one the nodes use. A sample that
// does not decode (cut short, an unknown encapsulation, a length past its end) or whose fields
// contradict each other (an image whose data is not height x step bytes) is refused with the reason.
// No DDS entities: bytes in, messages out.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/topics.h"
#include "monitoring/node_table.h"

namespace asparagus::monitoring {

// The bytes as a sample of `PubSubType` (encapsulation header included); nullopt with *error set
// when they do not decode.
template <class PubSubType>
std::optional<typename PubSubType::type> Decode(const std::vector<uint8_t>& bytes, std::string* error);

// Whether `bytes` decode as the type of catalogue topic `topic` (any topic of common/topics.h);
// *error says why not. A topic outside common/topics.h is accepted unchecked.
bool DecodesAsTopic(const std::string& topic, const std::vector<uint8_t>& bytes, std::string* error);

// The checks beyond decoding, for the types a monitor draws.
std::optional<std::string> ImageProblem(const sensor_msgs::msg::Image& image);

std::vector<StatusReport> ToStatusReports(const diagnostic_msgs::msg::DiagnosticArray& array);

namespace decode_detail {
bool Deserialize(eprosima::fastdds::dds::TopicDataType& type, const std::vector<uint8_t>& bytes, void* sample,
                 std::string* error);
}  // namespace decode_detail

template <class PubSubType>
std::optional<typename PubSubType::type> Decode(const std::vector<uint8_t>& bytes, std::string* error) {
  PubSubType type;
  typename PubSubType::type sample;
  if (!decode_detail::Deserialize(type, bytes, &sample, error)) return std::nullopt;
  return sample;
}

}  // namespace asparagus::monitoring
