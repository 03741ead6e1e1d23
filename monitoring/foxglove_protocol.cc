#include "monitoring/foxglove_protocol.h"

#include <nlohmann/json.hpp>

#include <stdexcept>

namespace asparagus::monitoring {

using nlohmann::json;

std::string ServerInfoJson(const std::string& name, const std::string& session_id) {
  return json{{"op", "serverInfo"},
              {"name", name},
              {"capabilities", json::array()},
              {"supportedEncodings", json::array()},
              {"metadata", json::object()},
              {"sessionId", session_id}}
      .dump();
}

std::string AdvertiseJson(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const Channel& c : channels) {
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", "cdr"},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "omgidl"}});
  }
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string StatusJson(StatusLevel level, const std::string& message) {
  return json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump();
}

std::string MessageDataFrame(uint32_t subscription_id, TimeNs receive_time_ns, const uint8_t* payload, size_t size) {
  std::string frame(13 + size, '\0');
  frame[0] = 0x01;
  for (int i = 0; i < 4; ++i) frame[1 + i] = static_cast<char>((subscription_id >> (8 * i)) & 0xff);
  const uint64_t t = static_cast<uint64_t>(receive_time_ns);
  for (int i = 0; i < 8; ++i) frame[5 + i] = static_cast<char>((t >> (8 * i)) & 0xff);
  if (size > 0) frame.replace(13, size, reinterpret_cast<const char*>(payload), size);
  return frame;
}

namespace {

uint32_t Id(const json& object, const char* field) {
  const auto it = object.find(field);
  if (it == object.end() || !it->is_number_unsigned() || it->get<uint64_t>() > UINT32_MAX) {
    throw std::invalid_argument(std::string("\"") + field + "\" must be an unsigned 32-bit number");
  }
  return it->get<uint32_t>();
}

const json& ArrayField(const json& object, const char* field) {
  const auto it = object.find(field);
  if (it == object.end() || !it->is_array()) throw std::invalid_argument(std::string("\"") + field + "\" must be an array");
  return *it;
}

}  // namespace

ClientRequest ParseClientRequest(const std::string& text) {
  const json message = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (message.is_discarded()) throw std::invalid_argument("not JSON");
  if (!message.is_object() || !message.contains("op") || !message["op"].is_string()) {
    throw std::invalid_argument("not an object with a string \"op\"");
  }
  ClientRequest r;
  const std::string op = message["op"].get<std::string>();
  if (op == "subscribe") {
    r.op = ClientRequest::Op::kSubscribe;
    for (const json& s : ArrayField(message, "subscriptions")) {
      if (!s.is_object()) throw std::invalid_argument("a subscription must be an object");
      r.subscriptions.emplace_back(Id(s, "id"), Id(s, "channelId"));
    }
  } else if (op == "unsubscribe") {
    r.op = ClientRequest::Op::kUnsubscribe;
    for (const json& id : ArrayField(message, "subscriptionIds")) {
      if (!id.is_number_unsigned() || id.get<uint64_t>() > UINT32_MAX) {
        throw std::invalid_argument("\"subscriptionIds\" must hold unsigned 32-bit numbers");
      }
      r.unsubscriptions.push_back(id.get<uint32_t>());
    }
  } else {
    r.ignored_op = op;
  }
  return r;
}

std::optional<std::string> Subscriptions::Subscribe(uint32_t subscription_id, uint32_t channel_id, bool known_channel) {
  if (!known_channel) return "subscription " + std::to_string(subscription_id) + ": no channel " + std::to_string(channel_id);
  if (by_subscription_.count(subscription_id)) {
    return "subscription id " + std::to_string(subscription_id) + " is already in use";
  }
  if (SubscriptionOf(channel_id)) return "channel " + std::to_string(channel_id) + " is already subscribed";
  by_subscription_[subscription_id] = channel_id;
  return std::nullopt;
}

std::optional<std::string> Subscriptions::Unsubscribe(uint32_t subscription_id) {
  if (by_subscription_.erase(subscription_id) == 0) return "no subscription " + std::to_string(subscription_id);
  return std::nullopt;
}

std::optional<uint32_t> Subscriptions::SubscriptionOf(uint32_t channel_id) const {
  for (const auto& [subscription, channel] : by_subscription_) {
    if (channel == channel_id) return subscription;
  }
  return std::nullopt;
}

std::vector<uint32_t> Subscriptions::Channels() const {
  std::vector<uint32_t> channels;
  for (const auto& [subscription, channel] : by_subscription_) channels.push_back(channel);
  return channels;
}

}  // namespace asparagus::monitoring
