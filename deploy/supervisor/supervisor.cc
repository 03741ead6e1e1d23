#include "deploy/supervisor/supervisor.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "common/config.h"
#include "common/log.h"

namespace asparagus::deploy {

std::string DescribeExit(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    return "killed by signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  }
  return "status " + std::to_string(status);
}

namespace {

// Applies the process's real-time settings to the calling process (the child, before exec): the
// first that fails, as a message; empty when all applied.
std::string ApplyRealTime(const config::SupervisedProcess& spec) {
  auto failed = [](const std::string& what) { return "cannot " + what + ": " + std::strerror(errno); };
  if (spec.cpu_size() > 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (uint32_t cpu : spec.cpu()) CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) return failed("set its CPU affinity");
  }
  if (spec.has_nice() && setpriority(PRIO_PROCESS, 0, spec.nice()) != 0) {
    return failed("set nice " + std::to_string(spec.nice()));
  }
  if (spec.has_fifo_priority()) {
    sched_param param{};
    param.sched_priority = static_cast<int>(spec.fifo_priority());
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      return failed("run under SCHED_FIFO at priority " + std::to_string(spec.fifo_priority()));
    }
  }
  if (spec.has_memlock_mib()) {
    const rlim_t bytes = static_cast<rlim_t>(spec.memlock_mib()) << 20;
    const rlimit limit{bytes, bytes};
    if (setrlimit(RLIMIT_MEMLOCK, &limit) != 0) {
      return failed("set RLIMIT_MEMLOCK to " + std::to_string(spec.memlock_mib()) + " MiB");
    }
  }
  return "";
}

// A CPU that this machine does not have is a configuration error, found before anything starts.
void CheckCpus(const config::SupervisorConfig& config) {
  const long cpus = sysconf(_SC_NPROCESSORS_CONF);
  for (const auto& p : config.process()) {
    for (uint32_t cpu : p.cpu()) {
      if (cpu >= static_cast<uint32_t>(cpus) || cpu >= CPU_SETSIZE) {
        throw ConfigError("process \"" + p.name() + "\": cpu " + std::to_string(cpu) +
                          " does not exist (this machine has CPUs 0-" + std::to_string(cpus - 1) + ")\n");
      }
    }
  }
}

}  // namespace

Supervisor::Supervisor(config::SupervisorConfig config) : config_(std::move(config)) {
  CheckCpus(config_);
  for (const auto& p : config_.process()) children_.push_back(Child{p});
}

Supervisor::~Supervisor() { StopAll(); }

TimeNs Supervisor::Elapsed() const { return MonotonicNow() - start_ns_; }

void Supervisor::Record(const std::string& process, const std::string& what) {
  events_.push_back({Elapsed(), process, what});
  LogInfo("supervisor", process, ": ", what);
}

void Supervisor::Start(Child& child) {
  std::vector<std::string> args(child.spec.argv().begin(), child.spec.argv().end());
  const pid_t pid = fork();
  if (pid < 0) {
    Record(child.spec.name(), std::string("cannot fork: ") + std::strerror(errno));
    return;
  }
  if (pid == 0) {
    // The child: its own process group, so a terminal's Ctrl-C reaches the supervisor only and the
    // shutdown keeps its order; and it dies with the supervisor.
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (!child.spec.log_file().empty()) {
      const int fd = open(child.spec.log_file().c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
    }
    for (const std::string& kv : child.spec.env()) putenv(strdup(kv.c_str()));
    const std::string refused = ApplyRealTime(child.spec);
    if (!refused.empty()) {
      std::fprintf(stderr, "supervisor: %s: %s\n", child.spec.name().c_str(), refused.c_str());
      _exit(126);
    }
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    std::fprintf(stderr, "supervisor: cannot run %s: %s\n", argv[0], std::strerror(errno));
    _exit(127);
  }
  child.pid = pid;
  child.restart_at_ns = -1;
  Record(child.spec.name(), "started (pid " + std::to_string(pid) + ")");
}

void Supervisor::OnExit(Child& child, int status) {
  child.pid = -1;
  Record(child.spec.name(), DescribeExit(status));
  if (!child.spec.restart()) return;
  const double backoff = std::min(config_.max_backoff_s(),
                                  config_.restart_backoff_s() * std::pow(2.0, child.restarts));
  child.restart_at_ns = Elapsed() + FromSeconds(backoff);
}

bool Supervisor::Supervise(int* result) {
  int status = 0;
  pid_t pid;
  bool done = false;
  while ((pid = waitpid(-1, &status, WNOHANG)) > 0) {
    for (Child& c : children_) {
      if (c.pid != pid) continue;
      const bool is_done_process = c.spec.name() == config_.done_when_exits();
      if (is_done_process) c.spec.set_restart(false);
      OnExit(c, status);
      if (is_done_process) {
        done = true;
        *result = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
    }
  }
  for (Child& c : children_) {
    if (!done && c.pid < 0 && c.restart_at_ns >= 0 && Elapsed() >= c.restart_at_ns) {
      ++c.restarts;
      Record(c.spec.name(), "restarting (restart " + std::to_string(c.restarts) + ")");
      Start(c);
    }
  }
  return done;
}

int Supervisor::Run(const std::function<bool()>& stop_requested) {
  start_ns_ = MonotonicNow();
  int result = 130;
  bool done = false;
  // Child exits are polled: a signal-driven wake-up would buy nothing at this time scale. While
  // a process waits for its file or start delay, the started ones are supervised all the same:
  // the one that should write the file may have died.
  auto wait = [&](TimeNs until, const std::function<bool()>& ready) {
    while (!ready() && MonotonicNow() < until && !done && !stop_requested()) {
      done = Supervise(&result);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  for (Child& c : children_) {
    if (c.spec.has_wait_for_file()) {
      const std::string& file = c.spec.wait_for_file();
      wait(MonotonicNow() + FromSeconds(120), [&] { return access(file.c_str(), F_OK) == 0; });
      if (done || stop_requested()) break;
      if (access(file.c_str(), F_OK) != 0) Record(c.spec.name(), "started without " + file);
    }
    if (done || stop_requested()) break;
    Start(c);
    wait(MonotonicNow() + FromSeconds(c.spec.start_delay_s()), [] { return false; });
  }
  while (!done && !stop_requested()) {
    done = Supervise(&result);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  StopAll();
  return result;
}

void Supervisor::StopAll() {
  // Reverse start order: consumers stop before the producers they read from.
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    it->restart_at_ns = -1;
    if (it->pid > 0) kill(it->pid, SIGINT);
  }
  const TimeNs deadline = MonotonicNow() + FromSeconds(config_.stop_timeout_s());
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    Child& c = *it;
    while (c.pid > 0) {
      int status = 0;
      const pid_t r = waitpid(c.pid, &status, WNOHANG);
      if (r == c.pid || (r < 0 && errno == ECHILD)) {
        c.pid = -1;
        Record(c.spec.name(), "stopped (" + DescribeExit(status) + ")");
        break;
      }
      if (MonotonicNow() >= deadline) {
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &status, 0);
        c.pid = -1;
        killed_any_ = true;
        Record(c.spec.name(), "did not stop in time: killed");
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  if (killed_any_) {
    // A killed Fast DDS participant leaves its shared-memory segments behind.
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) LogWarn("supervisor", "fastdds shm clean failed");
    killed_any_ = false;
  }
}

std::vector<std::pair<std::string, int>> Supervisor::Restarts() const {
  std::vector<std::pair<std::string, int>> out;
  for (const Child& c : children_) out.emplace_back(c.spec.name(), c.restarts);
  return out;
}

std::string Supervisor::Summary() const {
  std::string out;
  for (const Child& c : children_) {
    if (c.restarts == 0) continue;
    out += "  " + c.spec.name() + ": restarted " + std::to_string(c.restarts) + " time(s);";
    for (const Event& e : events_) {
      if (e.process == c.spec.name() && e.what.rfind("started", 0) != 0 && e.what.rfind("restarting", 0) != 0 &&
          e.what.rfind("stopped", 0) != 0) {
        char at[32];
        std::snprintf(at, sizeof at, " at %.1f s", ToSeconds(e.at_ns));
        out += " " + e.what + at + ";";
      }
    }
    out += "\n";
  }
  if (out.empty()) out = "  every process ran without a restart\n";
  return out;
}

}  // namespace asparagus::deploy
