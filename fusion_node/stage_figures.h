// What fusion_node reports in its diagnostics besides the synchroniser's counters: issue 36's
// stages and the instants' counts. Pure: the caller passes its clocks' readings.
#pragma once

#include <cstdint>
#include <string>

#include "common/stats.h"
#include "common/time.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion {

struct StageFigures {
  // A tile's DDS transfer (its source stamp to its reception), the wait from an instant's first
  // tile to its fusion, the fusion (Find alone), and trigger to hypotheses written; in ms.
  RecentPercentiles tile_transfer_ms{2048}, wait_ms{2048}, fuse_ms{2048}, trigger_to_hypotheses_ms{2048};
  uint64_t instants = 0, hypotheses = 0, degraded = 0;
  // The cameras missing from the last degraded instant, comma-separated; the node clears it at
  // each report.
  std::string last_missing;

  // `fuse_start_ns`, `fuse_end_ns`: the monotonic clock of Instant::first_tile_ns; `written_ns`:
  // the wall clock of the instant's trigger stamp, when its hypotheses were written.
  void AddInstant(const Instant& instant, const FusionResult& result, TimeNs fuse_start_ns, TimeNs fuse_end_ns,
                  TimeNs written_ns);
};

}  // namespace asparagus::fusion
