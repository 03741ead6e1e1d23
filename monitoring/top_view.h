// asparagus_top's screen: one block per node (state, age of its last report, report rate, the rates,
// drops and latency percentiles it reports), under a header naming the problems of rt/diagnostics
// itself (no writer, samples that do not decode). Pure text; the executable draws it.
#pragma once

#include <string>
#include <vector>

#include "monitoring/node_table.h"

namespace asparagus::monitoring {

struct TopScreen {
  std::string title;                  // "asparagus_top  domain 42  12:00:01"
  std::vector<std::string> problems;  // "rt/diagnostics: no writer"
  std::vector<NodeView> nodes;
};

// The lines of the screen, each cut to `width` columns (0: not cut).
std::vector<std::string> RenderTop(const TopScreen& screen, size_t width);

}  // namespace asparagus::monitoring
