#include "monitoring/send_queue.h"

#include <algorithm>
#include <stdexcept>

namespace asparagus::monitoring {

SendQueue::SendQueue(size_t limit_bytes) : limit_bytes_(limit_bytes) {
  if (limit_bytes == 0) throw std::invalid_argument("SendQueue: the limit must be > 0 bytes");
}

size_t SendQueue::Push(OutgoingMessage message) {
  if (!message.droppable) {
    queue_.push_back(std::move(message));
    return 0;
  }
  const size_t size = message.payload->size();
  if (size > limit_bytes_) {
    ++dropped_messages_;
    dropped_bytes_ += size;
    return 1;
  }
  size_t dropped = 0;
  while (bytes_ + size > limit_bytes_) {
    DropOldestData();
    ++dropped;
  }
  bytes_ += size;
  queue_.push_back(std::move(message));
  return dropped;
}

void SendQueue::DropOldestData() {
  const auto oldest = std::find_if(queue_.begin(), queue_.end(), [](const OutgoingMessage& m) { return m.droppable; });
  // bytes_ > 0 means a droppable message is queued.
  bytes_ -= oldest->payload->size();
  ++dropped_messages_;
  dropped_bytes_ += oldest->payload->size();
  queue_.erase(oldest);
}

std::optional<OutgoingMessage> SendQueue::Pop() {
  if (queue_.empty()) return std::nullopt;
  OutgoingMessage m = std::move(queue_.front());
  queue_.pop_front();
  if (m.droppable) bytes_ -= m.payload->size();
  return m;
}

}  // namespace asparagus::monitoring
