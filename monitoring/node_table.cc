#include "monitoring/node_table.h"

#include <algorithm>
#include <cstdio>

namespace asparagus::monitoring {
namespace {

constexpr size_t kStatusTimesKept = 8;

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool Contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

bool IsDropCount(const std::string& key) {
  if (EndsWith(key, "_ms") || Contains(key, "_ms_") || Contains(key, "reason") || Contains(key, "last_")) return false;
  for (const char* part : {"dropped", "lost", "missed", "failed", "late", "bad", "rejected", "stalls"}) {
    if (Contains(key, part)) return true;
  }
  return false;
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", s);
  return text;
}

}  // namespace

const char* ToString(NodeState state) {
  switch (state) {
    case NodeState::kOk: return "OK";
    case NodeState::kWarn: return "WARN";
    case NodeState::kError: return "ERROR";
    case NodeState::kStale: return "STALE";
    case NodeState::kGone: return "GONE";
  }
  return "?";
}

void ClassifyFigures(const KeyValues& values, KeyValues* rates, KeyValues* drops, std::vector<LatencyFigure>* latencies) {
  for (const auto& [key, value] : values) {
    if (EndsWith(key, "_hz") || EndsWith(key, "_mb_s") || EndsWith(key, "_per_s")) rates->emplace_back(key, value);
    if (IsDropCount(key)) drops->emplace_back(key, value);
    for (const char* suffix : {"_p50", "_p99", "_max"}) {
      if (!EndsWith(key, suffix)) continue;
      const std::string name = key.substr(0, key.size() - 4);
      if (!EndsWith(name, "_ms")) continue;
      auto it = std::find_if(latencies->begin(), latencies->end(), [&](const LatencyFigure& l) { return l.name == name; });
      if (it == latencies->end()) it = latencies->insert(latencies->end(), LatencyFigure{name, "", "", ""});
      (suffix[2] == '5' ? it->p50 : suffix[2] == '9' ? it->p99 : it->max) = value;
    }
  }
}

NodeTable::NodeTable(NodeTableOptions options) : options_(options) {}

void NodeTable::Heard(Node& node, TimeNs now, const WriterGuid& writer) {
  node.last_report = now;
  node.writers.insert(writer);
  node.gone_since.reset();
}

void NodeTable::OnStatus(TimeNs now, const StatusReport& status, const WriterGuid& writer) {
  Node& node = nodes_[status.name];
  Heard(node, now, writer);
  node.status = status;
  node.status_times.push_back(now);
  if (node.status_times.size() > kStatusTimesKept) node.status_times.pop_front();
}

void NodeTable::OnProgress(TimeNs now, const std::string& name, const NodeProgress& progress, const WriterGuid& writer) {
  Node& node = nodes_[name];
  Heard(node, now, writer);
  node.progress = progress;
  node.progress_times.push_back(now);
  while (!node.progress_times.empty() && node.progress_times.front() < now - FromSeconds(options_.rate_window_s)) {
    node.progress_times.pop_front();
  }
  node.progress_recent.push_back(now);
  if (node.progress_recent.size() > kStatusTimesKept) node.progress_recent.pop_front();
}

void NodeTable::SetPresentWriters(TimeNs now, const std::set<WriterGuid>& writers) {
  for (auto& [name, node] : nodes_) {
    const bool present = std::any_of(node.writers.begin(), node.writers.end(),
                                     [&](const WriterGuid& w) { return writers.count(w) > 0; });
    if (present) {
      node.gone_since.reset();
    } else if (!node.gone_since) {
      node.gone_since = now;
    }
  }
}

NodeView NodeTable::ViewOf(const std::string& name, const Node& node, TimeNs now) const {
  NodeView v;
  v.name = name;
  v.report_age_s = ToSeconds(now - node.last_report);
  const auto& times = node.status_times;
  if (times.size() >= 2 && times.back() > times.front()) {
    v.diagnostics_hz = (times.size() - 1) / ToSeconds(times.back() - times.front());
  }
  if (node.progress) {
    v.progress = node.progress;
    const TimeNs window_start = now - FromSeconds(options_.rate_window_s);
    const auto in_window = std::count_if(node.progress_times.begin(), node.progress_times.end(),
                                         [&](TimeNs t) { return t >= window_start; });
    v.instants_hz = in_window / options_.rate_window_s;
  }
  if (node.status) {
    v.message = node.status->message;
    v.hardware_id = node.status->hardware_id;
    v.values = node.status->values;
    ClassifyFigures(v.values, &v.rates, &v.drops, &v.latencies);
    const uint8_t level = node.status->level;
    v.state = level == 0 ? NodeState::kOk : level == 1 ? NodeState::kWarn : level == 2 ? NodeState::kError : NodeState::kStale;
  }
  if (!node.status) v.message = "no diagnostics (progress only)";
  const std::optional<double> stale_after_s = StaleAfter(node, v.diagnostics_hz);
  if (node.gone_since) {
    v.state = NodeState::kGone;
    v.message = "left the system " + Seconds(ToSeconds(now - *node.gone_since)) + " ago (its DDS writers are gone)";
  } else if (stale_after_s && v.report_age_s > *stale_after_s) {
    v.state = NodeState::kStale;
    v.message = "no report for " + Seconds(v.report_age_s) + " (last: " + v.message + ")";
  }
  return v;
}

std::optional<double> NodeTable::StaleAfter(const Node& node, double diagnostics_hz) const {
  double period_s = 1.0;  // a node's first report: as if it reported at 1 Hz, the nodes' default
  if (diagnostics_hz > 0) {
    period_s = 1 / diagnostics_hz;
  } else if (!node.status) {
    const auto& t = node.progress_recent;
    if (t.size() < 2) return std::nullopt;
    period_s = ToSeconds(t.back() - t.front()) / static_cast<double>(t.size() - 1);
  }
  return std::max(options_.stale_min_s, options_.stale_periods * period_s);
}

std::vector<NodeView> NodeTable::View(TimeNs now) const {
  std::vector<NodeView> views;
  for (const auto& [name, node] : nodes_) views.push_back(ViewOf(name, node, now));
  return views;
}

}  // namespace asparagus::monitoring
