#include "common/node_main.h"

#include <malloc.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <exception>
#include <mutex>
#include <string>
#include <vector>
#include <condition_variable>

#include "common/config.h"

namespace asparagus {
namespace {

std::mutex mutex;
std::condition_variable cv;
volatile std::sig_atomic_t signalled = 0;
bool requested = false;

void OnSignal(int) { signalled = 1; }

}  // namespace

bool ShutdownRequested() {
  std::lock_guard<std::mutex> lock(mutex);
  return requested || signalled;
}

void RequestShutdown() {
  std::lock_guard<std::mutex> lock(mutex);
  requested = true;
  cv.notify_all();
}

bool WaitForShutdown(std::chrono::nanoseconds timeout) {
  // A signal handler cannot notify a condition variable safely; poll the flag at a short period.
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mutex);
  while (!requested && !signalled) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return false;
    cv.wait_for(lock, std::min<std::chrono::nanoseconds>(deadline - now, std::chrono::milliseconds(20)));
  }
  return true;
}

int RunMain(const char* program, const std::function<int()>& body) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  try {
    return body();
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: configuration rejected:\n%s", program, e.what());
    return kConfigErrorExitCode;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
}

void KeepFreedMemory() {
  // A node frees and allocates megabytes every instant (tiles, images, checkpoints). glibc gave
  // them back to the kernel (trim; mmap above a threshold that moves with what was freed) and the
  // next instant faulted them in again page by page: 29% of fusion_node's CPU (issue 36, perf on
  // lockstep lab 1), and the tracker's checkpoint paid it whenever no freed sample had moved the
  // threshold up. Fixed thresholds: never trim, mmap only from 32 MB (glibc's largest), as
  // real-time Linux guides advise. What stays mapped is the peak of a few instants' buffers.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, -1);
}

void LockMemory() {
  // A page fault on the frame path costs more than a frame period; lock what is mapped and what
  // will be.
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return;
  const int error = errno;
  rlimit limit{};
  getrlimit(RLIMIT_MEMLOCK, &limit);
  const std::string soft = limit.rlim_cur == RLIM_INFINITY ? "unlimited" : std::to_string(limit.rlim_cur >> 10) + " KiB";
  throw std::runtime_error(std::string("cannot lock its memory (--lock-memory): ") + std::strerror(error) +
                           "; RLIMIT_MEMLOCK is " + soft +
                           " (LimitMEMLOCK=infinity in its systemd unit, memlock_mib for the supervisor)");
}

int RunNodeMain(int argc, char** argv, const char* program, int (*run)(const std::string& config_path)) {
  return RunMain(program, [&]() -> int {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.size() == 1 && (args[0] == "--help" || args[0] == "-h")) {
      std::printf("usage: %s [--lock-memory] CONFIG.pbtxt\n  Runs the node on the configuration "
                  "(deploy/config/%s.pbtxt is the shipped example; config_check checks one). Stops on "
                  "SIGINT or SIGTERM.\n  --lock-memory  lock its pages in RAM (needs RLIMIT_MEMLOCK above "
                  "its size)\n",
                  program, program);
      return 0;
    }
    const bool lock_memory = !args.empty() && args[0] == "--lock-memory";
    if (lock_memory) args.erase(args.begin());
    if (args.size() != 1 || args[0].empty() || args[0][0] == '-') {
      std::fprintf(stderr, "usage: %s [--lock-memory] CONFIG.pbtxt\n", program);
      return kConfigErrorExitCode;
    }
    KeepFreedMemory();
    if (lock_memory) LockMemory();
    return run(args[0]);
  });
}

}  // namespace asparagus
