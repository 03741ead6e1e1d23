#include "monitoring/decode.h"

#include <fastcdr/exceptions/Exception.h>

#include <exception>

#include "common/msg_conversions.h"

namespace asparagus::monitoring {

namespace decode_detail {

bool Deserialize(eprosima::fastdds::dds::TopicDataType& type, const std::vector<uint8_t>& bytes, void* sample,
                 std::string* error) {
  if (bytes.size() < 4) {
    *error = std::to_string(bytes.size()) + " bytes, shorter than the 4-byte encapsulation header";
    return false;
  }
  if (bytes[0] != 0 || bytes[1] > 1) {
    *error = "encapsulation " + std::to_string(bytes[0]) + "," + std::to_string(bytes[1]) + " is not CDR (0,0 or 0,1)";
    return false;
  }
  // The payload borrows the bytes (released before its destructor would free them).
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  payload.data = const_cast<uint8_t*>(bytes.data());
  payload.length = static_cast<uint32_t>(bytes.size());
  payload.max_size = payload.length;
  bool ok = false;
  try {
    ok = type.deserialize(&payload, sample);
    if (!ok) *error = "cut short: the fields need more than its " + std::to_string(bytes.size()) + " bytes";
  } catch (const eprosima::fastcdr::exception::Exception& e) {
    *error = std::string("does not decode: ") + e.what();
  } catch (const std::exception& e) {
    *error = std::string("does not decode: ") + e.what();
  }
  payload.data = nullptr;
  return ok;
}

}  // namespace decode_detail

bool DecodesAsTopic(const std::string& topic, const std::vector<uint8_t>& bytes, std::string* error) {
#define ASPARAGUS_DECODE_TOPIC(Id, Type, name, profile)                \
  if (topic == name) {                                                 \
    if (!Decode<Type>(bytes, error)) return false;                     \
    return true;                                                       \
  }
  ASPARAGUS_TOPICS(ASPARAGUS_DECODE_TOPIC)
#undef ASPARAGUS_DECODE_TOPIC
  return true;
}

std::optional<std::string> ImageProblem(const sensor_msgs::msg::Image& image) {
  const uint64_t expected = static_cast<uint64_t>(image.height()) * image.step();
  if (image.data().size() != expected) {
    return "data holds " + std::to_string(image.data().size()) + " bytes, height x step is " + std::to_string(expected);
  }
  if (image.encoding() == "mono8" && image.step() < image.width()) {
    return "step " + std::to_string(image.step()) + " is less than the width " + std::to_string(image.width());
  }
  return std::nullopt;
}

std::vector<StatusReport> ToStatusReports(const diagnostic_msgs::msg::DiagnosticArray& array) {
  std::vector<StatusReport> reports;
  for (const auto& s : array.status()) {
    StatusReport r;
    r.level = s.level();
    r.name = s.name();
    r.message = s.message();
    r.hardware_id = s.hardware_id();
    for (const auto& kv : s.values()) r.values.emplace_back(kv.key(), kv.value());
    reports.push_back(std::move(r));
  }
  return reports;
}

}  // namespace asparagus::monitoring
