// Runs the processes of a system, restarts those that die (with back-off), and stops them all
// cleanly: SIGINT first, SIGKILL after a timeout, then removes shared-memory segments that killed
// processes left behind.
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

#include "common/time.h"
#include "deploy/supervisor/supervisor_config.pb.h"

namespace asparagus::deploy {

class Supervisor {
 public:
  struct Event {
    TimeNs at_ns;  // since the start of the run (monotonic)
    std::string process;
    std::string what;
  };

  explicit Supervisor(config::SupervisorConfig config);
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Starts every process and supervises them until the done_when_exits process exits by itself
  // (returns its exit code) or `stop_requested` turns true (returns 130). Every process is stopped
  // before it returns.
  int Run(const std::function<bool()>& stop_requested);

  // Starts, exits, restarts and stops, in order.
  const std::vector<Event>& events() const { return events_; }
  // How often each process was restarted, in configuration order.
  std::vector<std::pair<std::string, int>> Restarts() const;
  // A few lines for the run's summary: one per process that was restarted or failed.
  std::string Summary() const;

 private:
  struct Child {
    config::SupervisedProcess spec;
    pid_t pid = -1;
    int restarts = 0;
    TimeNs restart_at_ns = -1;  // pending restart time, -1 when none
  };

  void Start(Child& child);
  void OnExit(Child& child, int status);
  // Reaps exited processes and restarts those due; true once the done process exited (its
  // exit status in `result`).
  bool Supervise(int* result);
  void StopAll();
  void Record(const std::string& process, const std::string& what);
  TimeNs Elapsed() const;

  config::SupervisorConfig config_;
  std::vector<Child> children_;
  std::vector<Event> events_;
  TimeNs start_ns_ = 0;
  bool killed_any_ = false;
};

// "exit code 3", "killed by signal 9 (Killed)".
std::string DescribeExit(int wait_status);

}  // namespace asparagus::deploy
