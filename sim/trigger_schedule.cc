#include "sim/trigger_schedule.h"

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace asparagus::sim {

void WriteTriggerSchedule(const std::string& path, const TriggerSchedule& s) {
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "first_trigger_stamp_ns %lld\nperiod_ns %lld\ntriggers %lld\nframe_indices",
               static_cast<long long>(s.first_stamp_ns), static_cast<long long>(s.period_ns),
               static_cast<long long>(s.triggers()));
  for (int64_t index : s.frame_indices) std::fprintf(f, " %lld", static_cast<long long>(index));
  std::fprintf(f, "\n");
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("cannot write " + path);
}

std::optional<TriggerSchedule> ReadTriggerSchedule(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  TriggerSchedule s;
  long long triggers = -1;
  std::string key;
  while (in >> key) {
    if (key == "first_trigger_stamp_ns") in >> s.first_stamp_ns;
    else if (key == "period_ns") in >> s.period_ns;
    else if (key == "triggers") in >> triggers;
    else if (key == "frame_indices") {
      for (long long i = 0, f; i < triggers && in >> f; ++i) s.frame_indices.push_back(f);
    } else {
      throw std::runtime_error(path + ": unknown key '" + key + "' in the trigger schedule");
    }
  }
  if (s.period_ns <= 0 || triggers <= 0 || s.triggers() != triggers) {
    throw std::runtime_error(path + ": malformed trigger schedule");
  }
  return s;
}

}  // namespace asparagus::sim
