// A sample of every topic of the system with every field filled, and what the MCAP ecosystem's
// decoder must read back from it: each field's value is set once, through Fields, which records it
// under its dotted path ("header.stamp.sec", "seen.1.begin") for tests/recording/mcap_check.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/topics.h"

namespace asparagus::testing {

// The expected decoded values of one message, as a JSON object. Each setter records the value
// and returns it, so a message is filled and described in one expression.
class Fields {
 public:
  double D(const std::string& path, double v);
  float F(const std::string& path, float v);
  int64_t I(const std::string& path, int64_t v);    // |v| < 2^53: a JSON number
  uint64_t U64(const std::string& path, uint64_t v);  // a JSON string (JavaScript's BigInt)
  std::string S(const std::string& path, const std::string& v);
  bool B(const std::string& path, bool v);
  std::string Json() const;

 private:
  std::vector<std::pair<std::string, std::string>> values_;
};

// The expectations of a recording for tests/recording/mcap_check/check_mcap.mjs --expect.
class Expectations {
 public:
  // Messages of `topic` are told apart by the value at `key`; others (not added) fail the check
  // unless `ignore_others`.
  void Topic(const std::string& topic, const std::string& key, int min_count, int max_count, bool ignore_others = false);
  Fields& Add(const std::string& topic);
  std::string Json() const;

 private:
  struct PerTopic {
    std::string key;
    int min_count = 1, max_count = 1;
    bool ignore_others = false;
    std::vector<Fields> messages;
  };
  std::map<std::string, PerTopic> topics_;
};

// Sample k of each topic (header.stamp.sec = 1000 + k; diagnostics: status.0.name "node_k").
// Tiles are 1000 x 600 px (600 kB).
asparagus_msgs::msg::GroundTile MakeTile(int k, Fields& f);
sensor_msgs::msg::Image MakeGroundImage(int k, Fields& f);
asparagus_msgs::msg::HypothesisArray MakeHypotheses(int k, Fields& f);
asparagus_msgs::msg::TrackArray MakeTracks(int k, Fields& f);
asparagus_msgs::msg::HarvestTarget MakeTarget(int k, Fields& f);
asparagus_msgs::msg::RigCalibration MakeCalibration(int k, Fields& f);
asparagus_msgs::msg::CalibFeatures MakeCalibFeatures(int k, Fields& f);
geometry_msgs::msg::TwistWithCovarianceStamped MakeOdometry(int k, Fields& f);
asparagus_msgs::msg::Progress MakeProgress(int k, Fields& f);
asparagus_msgs::msg::Trigger MakeTrigger(int k, Fields& f);
diagnostic_msgs::msg::DiagnosticArray MakeDiagnostics(int k, Fields& f);

// The serialized payload of `sample` (encapsulation header included), as the typed Fast DDS
// writer puts it on the wire.
template <class TopicT>
std::vector<uint8_t> Serialize(const typename TopicT::PubSubType::type& sample) {
  typename TopicT::PubSubType type;
  void* data = const_cast<typename TopicT::PubSubType::type*>(&sample);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(data)());
  type.serialize(data, &payload);
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

// The typed sample of serialized bytes (the inverse of Serialize); false when they do not decode.
template <class TopicT>
bool Deserialize(const uint8_t* bytes, size_t size, typename TopicT::PubSubType::type* sample) {
  typename TopicT::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  std::copy(bytes, bytes + size, payload.data);
  payload.length = static_cast<uint32_t>(size);
  return type.deserialize(&payload, sample);
}

}  // namespace asparagus::testing
