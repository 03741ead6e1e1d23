#include "common/worker.h"

#include <exception>

#include "common/log.h"

namespace asparagus {

LatestJobWorker::LatestJobWorker() : thread_([this] { Loop(); }) {}

LatestJobWorker::~LatestJobWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    pending_ = nullptr;
  }
  cv_.notify_all();
  thread_.join();
}

bool LatestJobWorker::Post(std::function<void()> job) {
  std::lock_guard<std::mutex> lock(mutex_);
  const bool replaced = static_cast<bool>(pending_);
  pending_ = std::move(job);
  cv_.notify_all();
  return !replaced;
}

bool LatestJobWorker::Busy() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_ || static_cast<bool>(pending_);
}

void LatestJobWorker::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    cv_.wait(lock, [this] { return stop_ || pending_; });
    if (stop_) return;
    std::function<void()> job = std::move(pending_);
    pending_ = nullptr;
    running_ = true;
    lock.unlock();
    try {
      job();
    } catch (const std::exception& e) {
      LogError("worker", "background job failed: ", e.what());
    }
    lock.lock();
    running_ = false;
  }
}

}  // namespace asparagus
