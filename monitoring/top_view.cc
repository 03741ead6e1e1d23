#include "monitoring/top_view.h"

#include <cstdio>

namespace asparagus::monitoring {
namespace {

std::string Join(const KeyValues& values) {
  std::string s;
  for (const auto& [k, v] : values) s += (s.empty() ? "" : "  ") + k + "=" + v;
  return s.empty() ? "-" : s;
}

std::string Latencies(const std::vector<LatencyFigure>& latencies) {
  std::string s;
  for (const LatencyFigure& l : latencies) {
    auto or_dash = [](const std::string& v) { return v.empty() ? std::string("-") : v; };
    s += (s.empty() ? "" : "  ") + l.name.substr(0, l.name.size() - 3) + " " + or_dash(l.p50) + "/" + or_dash(l.p99) +
         "/" + or_dash(l.max);
  }
  return s;
}

std::string Cut(const std::string& line, size_t width) { return width == 0 || line.size() <= width ? line : line.substr(0, width); }

}  // namespace

std::vector<std::string> RenderTop(const TopScreen& screen, size_t width) {
  std::vector<std::string> lines;
  lines.push_back(screen.title);
  for (const std::string& p : screen.problems) lines.push_back("! " + p);
  if (screen.nodes.empty()) lines.push_back("no node has reported on rt/diagnostics yet");
  char row[256];
  std::snprintf(row, sizeof row, "%-26s %-5s %7s %7s", "NODE", "STATE", "AGE s", "DIAG/s");
  lines.push_back(row);
  for (const NodeView& n : screen.nodes) {
    std::snprintf(row, sizeof row, "%-26s %-5s %7.1f %7.2f  %s", n.name.c_str(), ToString(n.state), n.report_age_s,
                  n.diagnostics_hz, n.message.c_str());
    lines.push_back(row);
    lines.push_back("    rates    " + Join(n.rates));
    lines.push_back("    drops    " + Join(n.drops));
    const std::string latencies = Latencies(n.latencies);
    lines.push_back("    latency  " + (latencies.empty() ? std::string("-") : latencies + "  (ms p50/p99/max)"));
  }
  for (std::string& line : lines) line = Cut(line, width);
  return lines;
}

}  // namespace asparagus::monitoring
