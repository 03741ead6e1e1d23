#include "common/node_main.h"

#include <csignal>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>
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

int RunNodeMain(int argc, char** argv, const char* program, int (*run)(const std::string& config_path)) {
  return RunMain(program, [&]() -> int {
    if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
      std::printf("usage: %s CONFIG.pbtxt\n  Runs the node on the configuration (deploy/config/%s.pbtxt is the shipped "
                  "example; config_check checks one). Stops on SIGINT or SIGTERM.\n",
                  program, program);
      return 0;
    }
    if (argc != 2 || argv[1][0] == '-') {
      std::fprintf(stderr, "usage: %s CONFIG.pbtxt\n", program);
      return kConfigErrorExitCode;
    }
    return run(argv[1]);
  });
}

}  // namespace asparagus
