#include "monitoring/topic_health.h"

namespace asparagus::monitoring {

TopicHealth::TopicHealth(std::vector<std::string> topics, double problem_window_s)
    : order_(std::move(topics)), problem_window_s_(problem_window_s) {
  for (const std::string& t : order_) topics_[t];
}

void TopicHealth::SetWriters(const std::string& topic, int writers) {
  if (topics_.count(topic)) topics_[topic].writers = writers;
}

void TopicHealth::OnSample(TimeNs now, const std::string& topic) {
  auto it = topics_.find(topic);
  if (it == topics_.end()) return;
  ++it->second.received;
  it->second.last_sample = now;
}

void TopicHealth::OnMalformed(TimeNs now, const std::string& topic, const std::string& problem) {
  auto it = topics_.find(topic);
  if (it == topics_.end()) return;
  ++it->second.received;
  ++it->second.malformed;
  it->second.last_problem = problem;
  it->second.last_malformed = now;
}

std::vector<TopicView> TopicHealth::View(TimeNs now) const {
  std::vector<TopicView> views;
  for (const std::string& name : order_) {
    const Entry& e = topics_.at(name);
    TopicView v;
    v.topic = name;
    v.writers = e.writers;
    v.received = e.received;
    v.malformed = e.malformed;
    v.last_problem = e.last_problem;
    if (e.last_sample >= 0) v.last_sample_age_s = ToSeconds(now - e.last_sample);
    if (e.last_malformed >= 0 && ToSeconds(now - e.last_malformed) <= problem_window_s_) {
      v.state = "malformed: " + std::to_string(e.malformed) + " of " + std::to_string(e.received) +
                " samples did not decode (last: " + e.last_problem + ")";
    } else if (e.writers == 0) {
      v.state = "no writer";
    } else if (e.received == 0) {
      v.state = "no data yet";
    } else {
      v.state = "ok";
    }
    views.push_back(v);
  }
  return views;
}

std::vector<std::string> TopicHealth::Problems(TimeNs now) const {
  std::vector<std::string> problems;
  for (const TopicView& v : View(now)) {
    if (v.state != "ok") problems.push_back(v.topic + ": " + v.state);
  }
  return problems;
}

}  // namespace asparagus::monitoring
