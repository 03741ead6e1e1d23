#include "common/log.h"

#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace asparagus {

LogLevel MinLogLevel() {
  static const LogLevel level = [] {
    const char* env = std::getenv("ASPARAGUS_LOG");
    const std::string v = env ? env : "info";
    if (v == "debug") return LogLevel::kDebug;
    if (v == "warn") return LogLevel::kWarn;
    if (v == "error") return LogLevel::kError;
    return LogLevel::kInfo;
  }();
  return level;
}

void LogLine(LogLevel level, std::string_view component, std::string_view text) {
  static const char* names[] = {"debug", "info", "warn", "error"};
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  std::fprintf(stderr, "%s %.*s: %.*s\n", names[static_cast<int>(level)],
               static_cast<int>(component.size()), component.data(), static_cast<int>(text.size()),
               text.data());
}

bool Throttle::Allow(TimeNs now_ns, uint64_t* suppressed) {
  TimeNs next = next_ns_.load();
  if (now_ns < next || !next_ns_.compare_exchange_strong(next, now_ns + period_ns_)) {
    held_.fetch_add(1);
    return false;
  }
  *suppressed = held_.exchange(0);
  return true;
}

}  // namespace asparagus
