// Logging to stderr, one line per event: "<level> <component>: <text>". Messages that can repeat
// at frame rate (a malformed sample, a camera fault) go through a Throttle.
#pragma once

#include <atomic>
#include <sstream>
#include <string>
#include <string_view>

#include "common/time.h"

namespace asparagus {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

// Lines below this level are dropped (default kInfo; ASPARAGUS_LOG=debug|info|warn|error).
LogLevel MinLogLevel();
void LogLine(LogLevel level, std::string_view component, std::string_view text);

// Lets one event through per period; counts the ones it held back.
class Throttle {
 public:
  explicit Throttle(TimeNs period_ns) : period_ns_(period_ns) {}
  // True when the caller should log now; *suppressed is the count held back since the last one.
  bool Allow(TimeNs now_ns, uint64_t* suppressed);

 private:
  TimeNs period_ns_;
  std::atomic<TimeNs> next_ns_{0};
  std::atomic<uint64_t> held_{0};
};

namespace log_detail {
template <class... Args>
std::string Join(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  return s.str();
}
}  // namespace log_detail

template <class... Args>
void LogInfo(std::string_view component, const Args&... args) {
  if (MinLogLevel() <= LogLevel::kInfo) LogLine(LogLevel::kInfo, component, log_detail::Join(args...));
}
template <class... Args>
void LogWarn(std::string_view component, const Args&... args) {
  if (MinLogLevel() <= LogLevel::kWarn) LogLine(LogLevel::kWarn, component, log_detail::Join(args...));
}
template <class... Args>
void LogError(std::string_view component, const Args&... args) {
  LogLine(LogLevel::kError, component, log_detail::Join(args...));
}
template <class... Args>
void LogDebug(std::string_view component, const Args&... args) {
  if (MinLogLevel() <= LogLevel::kDebug) LogLine(LogLevel::kDebug, component, log_detail::Join(args...));
}

}  // namespace asparagus
