#include "fusion_node/stage_figures.h"

namespace asparagus::fusion {

void StageFigures::AddInstant(const Instant& instant, const FusionResult& result, TimeNs fuse_start_ns,
                              TimeNs fuse_end_ns, TimeNs written_ns) {
  fuse_ms.Add(ToSeconds(fuse_end_ns - fuse_start_ns) * 1e3);
  // An instant fused without any tile (first_tile_ns 0) waited for none.
  if (instant.first_tile_ns > 0) wait_ms.Add(ToSeconds(fuse_start_ns - instant.first_tile_ns) * 1e3);
  trigger_to_hypotheses_ms.Add(ToSeconds(written_ns - instant.stamp_ns) * 1e3);
  ++instants;
  hypotheses += result.hypotheses.size();
  if (!instant.degraded()) return;
  ++degraded;
  last_missing.clear();
  for (const auto& id : instant.missing_cameras) last_missing += (last_missing.empty() ? "" : ",") + id;
}

}  // namespace asparagus::fusion
