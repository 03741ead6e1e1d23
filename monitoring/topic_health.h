// What a monitor can say of each topic it reads: how many writers it has, how many samples came and
// how many of them did not decode (with the last reason), and when the last one came. Pure.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus::monitoring {

struct TopicView {
  std::string topic;
  int writers = 0;
  uint64_t received = 0;
  uint64_t malformed = 0;
  std::string last_problem;  // why the last malformed sample was refused
  double last_sample_age_s = -1;  // -1: none yet
  // "ok", "no writer", "no data yet", or "malformed: N of M samples (last: ...)" (malformed within
  // the last problem_window_s).
  std::string state;
};

class TopicHealth {
 public:
  explicit TopicHealth(std::vector<std::string> topics, double problem_window_s = 10);
  void SetWriters(const std::string& topic, int writers);
  void OnSample(TimeNs now, const std::string& topic);
  void OnMalformed(TimeNs now, const std::string& topic, const std::string& problem);
  std::vector<TopicView> View(TimeNs now) const;
  // One line per topic with a problem ("rt/x: no writer"); empty when every topic is fine.
  std::vector<std::string> Problems(TimeNs now) const;

 private:
  struct Entry {
    int writers = 0;
    uint64_t received = 0, malformed = 0;
    std::string last_problem;
    TimeNs last_sample = -1, last_malformed = -1;
  };
  std::vector<std::string> order_;
  std::map<std::string, Entry> topics_;
  double problem_window_s_;
};

}  // namespace asparagus::monitoring
