#include "sim/trigger_schedule.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace asparagus::sim {

int64_t TriggerSchedule::Trigger(TimeNs stamp) const {
  if (stamps.empty()) return (stamp - first_stamp_ns + period_ns / 2) / period_ns;
  const auto after = std::lower_bound(stamps.begin(), stamps.end(), stamp);
  if (after == stamps.begin()) return stamp < stamps.front() - period_ns / 2 ? -1 : 0;
  if (after == stamps.end()) return stamp > stamps.back() + period_ns / 2 ? triggers() : triggers() - 1;
  const auto before = std::prev(after);
  return (stamp - *before <= *after - stamp ? before : after) - stamps.begin();
}

TimeNs TriggerSchedule::Stamp(int64_t trigger) const {
  if (!stamps.empty() && trigger >= 0 && trigger < triggers()) return stamps[static_cast<size_t>(trigger)];
  return first_stamp_ns + trigger * period_ns;
}

void WriteTriggerSchedule(const std::string& path, const TriggerSchedule& s) {
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "first_trigger_stamp_ns %lld\nperiod_ns %lld\ntriggers %lld\nframe_indices",
               static_cast<long long>(s.first_stamp_ns), static_cast<long long>(s.period_ns),
               static_cast<long long>(s.triggers()));
  for (int64_t index : s.frame_indices) std::fprintf(f, " %lld", static_cast<long long>(index));
  std::fprintf(f, "\npacing %s\n", s.lockstep ? "lockstep" : "realtime");
  if (!s.stamps.empty()) {
    std::fprintf(f, "stamps");
    for (TimeNs stamp : s.stamps) std::fprintf(f, " %lld", static_cast<long long>(stamp));
    std::fprintf(f, "\n");
  }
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
    } else if (key == "pacing") {
      std::string pacing;
      in >> pacing;
      s.lockstep = pacing == "lockstep";
    } else if (key == "stamps") {
      for (long long i = 0, t; i < triggers && in >> t; ++i) s.stamps.push_back(t);
    } else {
      throw std::runtime_error(path + ": unknown key '" + key + "' in the trigger schedule");
    }
  }
  if (s.period_ns <= 0 || triggers <= 0 || s.triggers() != triggers ||
      (!s.stamps.empty() && static_cast<long long>(s.stamps.size()) != triggers)) {
    throw std::runtime_error(path + ": malformed trigger schedule");
  }
  return s;
}

}  // namespace asparagus::sim
