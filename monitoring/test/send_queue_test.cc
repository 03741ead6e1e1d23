#include "monitoring/send_queue.h"

#include <gtest/gtest.h>

namespace asparagus::monitoring {
namespace {

OutgoingMessage Data(const std::string& text) { return {std::make_shared<const std::string>(text), true, true}; }
OutgoingMessage Control(const std::string& text) { return {std::make_shared<const std::string>(text), false, false}; }

TEST(SendQueue, DropsTheOldestDataWhenFull) {
  SendQueue q(10);
  EXPECT_EQ(q.Push(Data("aaaa")), 0u);
  EXPECT_EQ(q.Push(Data("bbbb")), 0u);
  EXPECT_EQ(q.bytes(), 8u);
  // 8 + 4 > 10: "aaaa" goes.
  EXPECT_EQ(q.Push(Data("cccc")), 1u);
  EXPECT_EQ(q.dropped_messages(), 1u);
  EXPECT_EQ(q.dropped_bytes(), 4u);
  EXPECT_EQ(*q.Pop()->payload, "bbbb");
  EXPECT_EQ(*q.Pop()->payload, "cccc");
  EXPECT_FALSE(q.Pop());
  EXPECT_EQ(q.bytes(), 0u);
}

TEST(SendQueue, ControlMessagesAreKeptAndNotCounted) {
  SendQueue q(6);
  q.Push(Control("serverInfo-is-long"));
  q.Push(Data("12345"));
  EXPECT_EQ(q.Push(Data("67890")), 1u);  // drops "12345", not the control message before it
  EXPECT_EQ(q.size(), 2u);
  EXPECT_EQ(*q.Pop()->payload, "serverInfo-is-long");
  EXPECT_EQ(*q.Pop()->payload, "67890");
}

TEST(SendQueue, AMessageLargerThanTheLimitIsDroppedItself) {
  SendQueue q(4);
  q.Push(Data("ab"));
  EXPECT_EQ(q.Push(Data("abcdefgh")), 1u);
  EXPECT_EQ(q.size(), 1u);
  EXPECT_EQ(*q.Pop()->payload, "ab");
  EXPECT_THROW(SendQueue(0), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::monitoring
