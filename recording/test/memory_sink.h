// A ByteSink in memory for the tests of recording/: it fails once `capacity` bytes are reached, as
// a full disk does (having written what fitted); with `reserves`, Reserve refuses what would not
// fit, as fallocate does. `bytes` may be read while another thread writes (take the lock).
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "recording/mcap.h"

namespace asparagus::recording::testing {

class MemorySink : public mcap::ByteSink {
 public:
  explicit MemorySink(size_t capacity = SIZE_MAX, bool reserves = false) : capacity_(capacity), reserves_(reserves) {}
  void Write(const uint8_t* data, size_t size) override {
    std::lock_guard<std::mutex> lock(mutex);
    const size_t fits = std::min(size, capacity_ - bytes.size());
    bytes.insert(bytes.end(), data, data + fits);
    if (fits < size) throw std::runtime_error("memory sink: No space left on device");
  }
  void Truncate(uint64_t size) override {
    std::lock_guard<std::mutex> lock(mutex);
    bytes.resize(size);
  }
  void Reserve(uint64_t size) override {
    std::lock_guard<std::mutex> lock(mutex);
    if (reserves_ && size > capacity_ - bytes.size()) throw std::runtime_error("memory sink: cannot reserve");
  }
  std::vector<uint8_t> Copy() {
    std::lock_guard<std::mutex> lock(mutex);
    return bytes;
  }
  std::mutex mutex;
  std::vector<uint8_t> bytes;

 private:
  size_t capacity_;
  bool reserves_;
};

// Forwards to a MemorySink the test keeps: a recorder owns its sinks and drops them.
struct SharedSink : mcap::ByteSink {
  explicit SharedSink(std::shared_ptr<MemorySink> s) : sink(std::move(s)) {}
  void Write(const uint8_t* d, size_t n) override { sink->Write(d, n); }
  void Truncate(uint64_t n) override { sink->Truncate(n); }
  void Reserve(uint64_t n) override { sink->Reserve(n); }
  std::shared_ptr<MemorySink> sink;
};

}  // namespace asparagus::recording::testing
