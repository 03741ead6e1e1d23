// What a recording keeps of a DDS topic besides its messages, in its MCAP Channel's metadata: the
// DDS type name (to register it again on replay) and the QoS of its writers.
//
//   dds_type        asparagus_msgs::msg::dds_::GroundTile_
//   reliability     best_effort | reliable
//   durability      volatile | transient_local | transient | persistent
//   history         keep_last | keep_all
//   history_depth   2
//   qos_profile     ground_tiles   (the writer profile in the loaded XML; absent for unknown topics)
//   writer          1              (which writer of the topic, in the order they first sent; absent
//                                  for the first, 0)
#pragma once

#include <map>
#include <string>

#include "common/endpoint_qos.h"
#include "recording/mcap.h"

namespace asparagus::recording {

struct ChannelInfo {
  std::string dds_type;
  EndpointQos qos;
  std::string qos_profile;  // "" when unknown
  int writer = 0;           // the topic's first writer 0, its next 1, ...
};

std::map<std::string, std::string> ToMetadata(const ChannelInfo& info);
// Throws std::invalid_argument naming the channel's topic and the key missing or invalid.
ChannelInfo FromChannel(const mcap::Channel& channel);

}  // namespace asparagus::recording
