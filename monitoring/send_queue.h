// One client's outgoing WebSocket messages, bounded in bytes. A slow client's queue fills; then the
// oldest data messages are dropped to make room for the newest, so that it sees the present late
// rather than the past forever, and no other client or DDS reader ever waits for it. Control messages
// (serverInfo, advertise, status) are never dropped. Not thread-safe: the server guards it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

namespace asparagus::monitoring {

struct OutgoingMessage {
  std::shared_ptr<const std::string> payload;
  bool binary = false;
  bool droppable = true;  // data (Message Data frames) may be dropped; control messages may not
};

class SendQueue {
 public:
  // `limit_bytes` > 0: the most the queued data messages may hold together.
  explicit SendQueue(size_t limit_bytes);

  // Queues `message`. A data message that would take the queue past its limit first drops the
  // oldest data messages; one larger than the limit alone is dropped itself. Returns how many
  // messages this call dropped (the new one included).
  size_t Push(OutgoingMessage message);
  // The oldest queued message, removed; nullopt when empty.
  std::optional<OutgoingMessage> Pop();

  size_t size() const { return queue_.size(); }
  size_t bytes() const { return bytes_; }
  uint64_t dropped_messages() const { return dropped_messages_; }
  uint64_t dropped_bytes() const { return dropped_bytes_; }

 private:
  void DropOldestData();

  size_t limit_bytes_;
  std::deque<OutgoingMessage> queue_;
  size_t bytes_ = 0;  // of the droppable messages queued
  uint64_t dropped_messages_ = 0;
  uint64_t dropped_bytes_ = 0;
};

}  // namespace asparagus::monitoring
