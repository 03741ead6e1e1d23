// A background thread that runs the newest job posted to it: work that must not stall a frame loop
// (rebuilding warp maps, extracting features). A job posted while one waits replaces it.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace asparagus {

class LatestJobWorker {
 public:
  LatestJobWorker();
  // Finishes the running job, drops a pending one.
  ~LatestJobWorker();
  LatestJobWorker(const LatestJobWorker&) = delete;
  LatestJobWorker& operator=(const LatestJobWorker&) = delete;

  // Queues `job`; returns false when it replaced a job that had not started.
  bool Post(std::function<void()> job);
  // True while a job runs or waits.
  bool Busy() const;

 private:
  void Loop();
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::function<void()> pending_;
  bool running_ = false;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace asparagus
