// Helpers for tests that use real DDS participants.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <sys/types.h>
#include <vector>

namespace asparagus::testing {

// A DDS domain id (0..232) of this test process: derived from the process id and the running
// test's name, so that concurrent test runs on one machine never see each other's samples.
uint32_t TestDomainId();

// Loads deploy/dds/qos.xml and deploy/dds/single_host.xml of the source tree, once per process.
void LoadSourceProfiles();

// A value set by one thread and awaited by another, with a deadline instead of a sleep.
template <class T>
class Latch {
 public:
  void Set(const T& value) {
    std::lock_guard<std::mutex> lock(mutex_);
    value_ = value;
    set_ = true;
    cv_.notify_all();
  }
  // True when set before the deadline; *out receives the value.
  bool WaitFor(std::chrono::milliseconds timeout, T* out) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return set_; })) return false;
    *out = value_;
    return true;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool set_ = false;
  T value_{};
};

// Polls `condition` every `period` until it holds or `timeout` passes; true when it held.
bool WaitUntil(const std::function<bool()>& condition, std::chrono::milliseconds timeout,
               std::chrono::milliseconds period = std::chrono::milliseconds(5));

// The pid of a running process `program` whose arguments begin with `args` (a node and its
// configuration file, as the supervisor starts it; a recorder and its "--out", FILE), or -1 when
// none runs. `program` is a whole path ("/.../build/bin/camera_node": that binary only) or its last
// components ("camera_node": any path ending in "/camera_node"); a process that names the program
// among its own arguments, such as a wrapper, is not it.
pid_t PidOf(const std::string& program, const std::vector<std::string>& args);

// The bytes of the file at `path`; empty when it cannot be read (not written yet).
std::string FileText(const std::string& path);

// A program run by a test, stopped (SIGINT, then SIGKILL after a deadline) when destroyed.
class ChildProcess {
 public:
  // Starts argv[0] (a path) with the arguments; output goes to `log_file` when given.
  explicit ChildProcess(const std::vector<std::string>& argv, const std::string& log_file = "");
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  // Sends SIGINT and waits up to `timeout`; returns the wait status (-1 when it had to be killed).
  int Stop(std::chrono::milliseconds timeout = std::chrono::milliseconds(10000));
  // True while it runs; when it has exited, *status receives its wait status.
  bool Running(int* status = nullptr);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

// A fresh temporary directory, removed with its contents when destroyed.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  // Writes `text` to path()/name and returns the file's path.
  std::string Write(const std::string& name, const std::string& text) const;

 private:
  std::string path_;
};

}  // namespace asparagus::testing
