#include "recording/channel_info.h"

#include <stdexcept>

namespace asparagus::recording {

std::map<std::string, std::string> ToMetadata(const ChannelInfo& info) {
  std::map<std::string, std::string> m = {
      {"dds_type", info.dds_type},
      {"reliability", ToString(info.qos.reliability)},
      {"durability", ToString(info.qos.durability)},
      {"history", ToString(info.qos.history)},
      {"history_depth", std::to_string(info.qos.depth)},
  };
  if (!info.qos_profile.empty()) m["qos_profile"] = info.qos_profile;
  if (info.writer != 0) m["writer"] = std::to_string(info.writer);
  return m;
}

ChannelInfo FromChannel(const mcap::Channel& channel) {
  auto value = [&](const std::string& key) -> const std::string& {
    const auto it = channel.metadata.find(key);
    if (it == channel.metadata.end() || it->second.empty()) {
      throw std::invalid_argument("channel " + std::to_string(channel.id) + " (" + channel.topic + ") has no metadata '" +
                                  key + "'");
    }
    return it->second;
  };
  auto invalid = [&](const std::string& key) {
    return std::invalid_argument("channel " + std::to_string(channel.id) + " (" + channel.topic + "): metadata '" + key +
                                 "' is '" + value(key) + "'");
  };
  ChannelInfo info;
  info.dds_type = value("dds_type");
  const auto reliability = ParseReliability(value("reliability"));
  const auto durability = ParseDurability(value("durability"));
  const auto history = ParseHistory(value("history"));
  if (!reliability) throw invalid("reliability");
  if (!durability) throw invalid("durability");
  if (!history) throw invalid("history");
  info.qos.reliability = *reliability;
  info.qos.durability = *durability;
  info.qos.history = *history;
  const std::string& depth = value("history_depth");
  if (depth.size() > 9 || depth.find_first_not_of("0123456789") != std::string::npos || std::stoi(depth) < 1) {
    throw invalid("history_depth");
  }
  info.qos.depth = std::stoi(depth);
  const auto profile = channel.metadata.find("qos_profile");
  if (profile != channel.metadata.end()) info.qos_profile = profile->second;
  if (channel.metadata.count("writer")) {
    const std::string& writer = value("writer");
    if (writer.size() > 4 || writer.find_first_not_of("0123456789") != std::string::npos) throw invalid("writer");
    info.writer = std::stoi(writer);
  }
  return info;
}

}  // namespace asparagus::recording
