// The Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1, foxglove/ws-protocol
// docs/spec.md), server side: the JSON messages the server sends, the client's subscribe and
// unsubscribe requests, and the binary Message Data frame. Channels carry DDS samples as MCAP does:
// encoding `cdr` (the RTPS serialized payload, header included), schema `omgidl` (the flattened IDL
// of common/topic_catalogue.h).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus::monitoring {

inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

struct Channel {
  uint32_t id = 0;
  std::string topic;
  std::string schema_name;  // the IDL type: "sensor_msgs::msg::Image"
  std::string schema;       // its IDL text
};

enum class StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

std::string ServerInfoJson(const std::string& name, const std::string& session_id);
std::string AdvertiseJson(const std::vector<Channel>& channels);
std::string StatusJson(StatusLevel level, const std::string& message);
// The binary Message Data frame: opcode 0x01, subscription id (uint32 LE), receive time in ns
// (uint64 LE), then the payload as is.
std::string MessageDataFrame(uint32_t subscription_id, TimeNs receive_time_ns, const uint8_t* payload, size_t size);

// A request of a client, as parsed.
struct ClientRequest {
  enum class Op { kSubscribe, kUnsubscribe, kIgnored } op = Op::kIgnored;
  std::vector<std::pair<uint32_t, uint32_t>> subscriptions;  // (subscription id, channel id)
  std::vector<uint32_t> unsubscriptions;                     // subscription ids
  std::string ignored_op;                                    // an op this server does not offer
};
// Parses a text message of a client; throws std::invalid_argument naming what is wrong (not JSON,
// no "op", a field of the wrong type).
ClientRequest ParseClientRequest(const std::string& text);

// One client's subscriptions: subscription id -> channel id.
class Subscriptions {
 public:
  // Adds a subscription; an error message (and no change) when the id is taken, or the client
  // already subscribes to the channel, or the channel is unknown (`known_channel`).
  std::optional<std::string> Subscribe(uint32_t subscription_id, uint32_t channel_id, bool known_channel);
  std::optional<std::string> Unsubscribe(uint32_t subscription_id);
  // The client's subscription id of `channel_id`, or nullopt.
  std::optional<uint32_t> SubscriptionOf(uint32_t channel_id) const;
  std::vector<uint32_t> Channels() const;

 private:
  std::map<uint32_t, uint32_t> by_subscription_;
};

}  // namespace asparagus::monitoring
