#include "monitoring/foxglove_protocol.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace asparagus::monitoring {
namespace {

using nlohmann::json;

TEST(FoxgloveProtocol, AdvertiseNamesSchemaAndEncodingsAsMcapDoes) {
  const json a = json::parse(AdvertiseJson({{3, "rt/diagnostics", "diagnostic_msgs::msg::DiagnosticArray", "struct X {};"}}));
  EXPECT_EQ(a["op"], "advertise");
  ASSERT_EQ(a["channels"].size(), 1u);
  const json& c = a["channels"][0];
  EXPECT_EQ(c["id"], 3);
  EXPECT_EQ(c["topic"], "rt/diagnostics");
  EXPECT_EQ(c["encoding"], "cdr");
  EXPECT_EQ(c["schemaName"], "diagnostic_msgs::msg::DiagnosticArray");
  EXPECT_EQ(c["schema"], "struct X {};");
  EXPECT_EQ(c["schemaEncoding"], "omgidl");
}

TEST(FoxgloveProtocol, ServerInfoAndStatus) {
  const json s = json::parse(ServerInfoJson("bridge", "17"));
  EXPECT_EQ(s["op"], "serverInfo");
  EXPECT_EQ(s["name"], "bridge");
  EXPECT_TRUE(s["capabilities"].empty());
  EXPECT_EQ(s["sessionId"], "17");
  const json st = json::parse(StatusJson(StatusLevel::kWarning, "no writer"));
  EXPECT_EQ(st["op"], "status");
  EXPECT_EQ(st["level"], 1);
  EXPECT_EQ(st["message"], "no writer");
}

TEST(FoxgloveProtocol, MessageDataFrameIsLittleEndian) {
  const uint8_t payload[] = {0, 1, 0, 0, 42};
  const std::string f = MessageDataFrame(0x01020304, 0x0a0b0c0d0e0f1011, payload, sizeof payload);
  ASSERT_EQ(f.size(), 13u + 5u);
  EXPECT_EQ(static_cast<uint8_t>(f[0]), 0x01);
  EXPECT_EQ(static_cast<uint8_t>(f[1]), 0x04);
  EXPECT_EQ(static_cast<uint8_t>(f[4]), 0x01);
  EXPECT_EQ(static_cast<uint8_t>(f[5]), 0x11);
  EXPECT_EQ(static_cast<uint8_t>(f[12]), 0x0a);
  EXPECT_EQ(static_cast<uint8_t>(f[17]), 42);
}

TEST(FoxgloveProtocol, ParsesSubscribeAndUnsubscribe) {
  const ClientRequest s = ParseClientRequest(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":7,"channelId":1}]})");
  EXPECT_EQ(s.op, ClientRequest::Op::kSubscribe);
  ASSERT_EQ(s.subscriptions.size(), 2u);
  EXPECT_EQ(s.subscriptions[1], std::make_pair(7u, 1u));
  const ClientRequest u = ParseClientRequest(R"({"op":"unsubscribe","subscriptionIds":[0,7]})");
  EXPECT_EQ(u.op, ClientRequest::Op::kUnsubscribe);
  EXPECT_EQ(u.unsubscriptions, (std::vector<uint32_t>{0, 7}));
  const ClientRequest other = ParseClientRequest(R"({"op":"getParameters","parameterNames":[]})");
  EXPECT_EQ(other.op, ClientRequest::Op::kIgnored);
  EXPECT_EQ(other.ignored_op, "getParameters");
}

TEST(FoxgloveProtocol, RejectsBadRequestsNamingTheProblem) {
  auto problem = [](const std::string& text) {
    try {
      ParseClientRequest(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(problem("{not json"), "not JSON");
  EXPECT_EQ(problem("[1]"), "not an object with a string \"op\"");
  EXPECT_EQ(problem(R"({"op":"subscribe"})"), "\"subscriptions\" must be an array");
  EXPECT_EQ(problem(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})"),
            "\"id\" must be an unsigned 32-bit number");
  EXPECT_EQ(problem(R"({"op":"unsubscribe","subscriptionIds":["a"]})"), "\"subscriptionIds\" must hold unsigned 32-bit numbers");
}

TEST(FoxgloveProtocol, SubscriptionsRefuseReusedIdsAndUnknownChannels) {
  Subscriptions s;
  EXPECT_FALSE(s.Subscribe(1, 5, true));
  EXPECT_EQ(*s.Subscribe(1, 6, true), "subscription id 1 is already in use");
  EXPECT_EQ(*s.Subscribe(2, 5, true), "channel 5 is already subscribed");
  EXPECT_EQ(*s.Subscribe(3, 99, false), "subscription 3: no channel 99");
  EXPECT_EQ(s.SubscriptionOf(5), 1u);
  EXPECT_FALSE(s.SubscriptionOf(6));
  EXPECT_FALSE(s.Unsubscribe(1));
  EXPECT_EQ(*s.Unsubscribe(1), "no subscription 1");
  EXPECT_TRUE(s.Channels().empty());
}

}  // namespace
}  // namespace asparagus::monitoring
