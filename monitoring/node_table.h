// Every node of the system as its reports show it: the last DiagnosticStatus it published on
// rt/diagnostics (state, message, figures), how often it reports, its progress through the instants
// (rt/asparagus/progress), and whether it is still there. A node is STALE once it has not reported
// for max(stale_min_s, stale_periods x its diagnostics period), GONE once every DDS writer it
// reported through has left (a process that ended cleanly: at once; a killed one: when its
// participant's lease runs out). A node that publishes no diagnostics goes stale by the period of its
// progress instead, and one that reported only once (the monitor's single progress message) only
// goes when it leaves. Pure: the caller passes the time and the writers present.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "common/lockstep.h"
#include "common/time.h"

namespace asparagus::monitoring {

using WriterGuid = std::array<uint8_t, 16>;
using KeyValues = std::vector<std::pair<std::string, std::string>>;

// One diagnostic_msgs/DiagnosticStatus.
struct StatusReport {
  uint8_t level = 0;  // 0 OK, 1 WARN, 2 ERROR, 3 STALE (DiagnosticStatus_Constants)
  std::string name;   // the node: "camera_node/cam0"
  std::string message;
  std::string hardware_id;
  KeyValues values;
};

struct NodeTableOptions {
  double stale_min_s = 1.0;   // a node is never stale sooner than this after its last report
  double stale_periods = 2.0; // ... nor before this many of its diagnostics periods have passed
  double rate_window_s = 2.0; // the window of the progress rate
};

enum class NodeState { kOk, kWarn, kError, kStale, kGone };
const char* ToString(NodeState state);  // "OK", "WARN", "ERROR", "STALE", "GONE"

struct LatencyFigure {
  std::string name;  // "trigger_to_tile_ms"
  std::string p50, p99, max;  // as reported; "" when not reported
};

struct NodeView {
  std::string name;
  NodeState state = NodeState::kOk;
  std::string message;        // the node's own, or why it is stale / gone
  std::string hardware_id;
  double report_age_s = 0;    // since its last report of either kind
  double diagnostics_hz = 0;  // how often its diagnostics came (0 until two did)
  std::optional<double> instants_hz;  // instants finished per second (progress), when it reports any
  std::optional<NodeProgress> progress;
  KeyValues rates;            // figures named *_hz, *_mb_s, *_per_s
  KeyValues drops;            // figures counting losses: *dropped*, *lost*, *missed*, *failed*, *late*, *bad*
  std::vector<LatencyFigure> latencies;  // figures named <x>_ms_p50 / _p99 / _max
  KeyValues values;           // every figure, as reported
};

class NodeTable {
 public:
  explicit NodeTable(NodeTableOptions options = {});

  void OnStatus(TimeNs now, const StatusReport& status, const WriterGuid& writer);
  // One asparagus_msgs/Progress of `node` (dds::FromMsg).
  void OnProgress(TimeNs now, const std::string& node, const NodeProgress& progress, const WriterGuid& writer);
  // The DDS writers present now (from discovery): a node none of whose writers is among them is gone.
  void SetPresentWriters(TimeNs now, const std::set<WriterGuid>& writers);

  // Every node seen, by name.
  std::vector<NodeView> View(TimeNs now) const;

 private:
  struct Node {
    std::optional<StatusReport> status;
    std::deque<TimeNs> status_times;    // the last few reports' receive times
    std::deque<TimeNs> progress_times;  // within the rate window
    std::deque<TimeNs> progress_recent; // the last few progress reports' receive times
    std::optional<NodeProgress> progress;
    TimeNs last_report = 0;
    std::set<WriterGuid> writers;
    std::optional<TimeNs> gone_since;
  };
  void Heard(Node& node, TimeNs now, const WriterGuid& writer);
  NodeView ViewOf(const std::string& name, const Node& node, TimeNs now) const;
  // Seconds without a report after which the node is stale; nullopt: never by time.
  std::optional<double> StaleAfter(const Node& node, double diagnostics_hz) const;

  NodeTableOptions options_;
  std::map<std::string, Node> nodes_;
};

// The figures of `values` sorted into rates, drops and latencies (as NodeView holds them).
void ClassifyFigures(const KeyValues& values, KeyValues* rates, KeyValues* drops, std::vector<LatencyFigure>* latencies);

}  // namespace asparagus::monitoring
