// A ROS 2 subscriber's view of a running main job (pipeline_test runs it in the job's network
// namespace): Cyclone DDS readers made as rmw_cyclonedds makes them (rmw_reader.h) print what they
// receive, one line per sample, until they have `images` ground images (best effort) and a status
// of every node named on the reliable diagnostics reader and any on the best-effort one.
//   ros2_listen DOMAIN IMAGES NODE[,NODE...] TIMEOUT_S
// Lines: "type TOPIC TYPE_NAME"; "image width=W height=H encoding=E is_bigendian=B step=S bytes=N
// frame_id=F stamp_ns=T"; "status reader=reliable|best_effort name=N level=L values=K". Exit 0
// once complete, 1 at the timeout (saying what is missing), 2 on bad arguments.
#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "ros2_types.h"
#include "tests/monitoring/ros2_interop/rmw_reader.h"

namespace {

using asparagus::ros2_interop::RmwReader;

struct Seen {
  int images = 0;
  std::set<std::string> reliable_names;
  int best_effort_statuses = 0;
};

dds_entity_t Reader(dds_entity_t participant, const dds_topic_descriptor_t* type, const char* topic,
                    dds_reliability_kind_t reliability) {
  std::string type_name;
  const dds_entity_t r = RmwReader(participant, type, topic, reliability, &type_name);
  if (r < 0) {
    std::fprintf(stderr, "ros2_listen: cannot make a reader of %s: %s\n", topic, dds_strretcode(r));
    std::exit(1);
  }
  std::printf("type %s %s\n", topic, type_name.c_str());
  return r;
}

// Takes what `reader` holds and hands each valid sample to `on_sample`.
template <class T, class OnSample>
void TakeAll(dds_entity_t reader, OnSample on_sample) {
  void* samples[4] = {};
  dds_sample_info_t info[4];
  const int n = dds_take(reader, samples, info, 4, 4);
  for (int i = 0; i < n; ++i) {
    if (info[i].valid_data) on_sample(*static_cast<const T*>(samples[i]));
  }
  if (n > 0) dds_return_loan(reader, samples, n);
}

void PrintImage(const sensor_msgs_msg_dds__Image_& m) {
  const int64_t stamp = int64_t{m.header.stamp.sec} * 1000000000 + m.header.stamp.nanosec;
  std::printf("image width=%u height=%u encoding=%s is_bigendian=%u step=%u bytes=%u frame_id=%s stamp_ns=%lld\n",
              m.width, m.height, m.encoding, m.is_bigendian, m.step, m.data._length, m.header.frame_id,
              static_cast<long long>(stamp));
}

void PrintStatuses(const diagnostic_msgs_msg_dds__DiagnosticArray_& m, const char* reader, Seen& seen) {
  for (uint32_t i = 0; i < m.status._length; ++i) {
    const auto& s = m.status._buffer[i];
    std::printf("status reader=%s name=%s level=%u values=%u\n", reader, s.name, s.level, s.values._length);
    if (reader[0] == 'r') seen.reliable_names.insert(s.name);
    else ++seen.best_effort_statuses;
  }
}

bool Complete(const Seen& seen, int images, const std::set<std::string>& nodes, std::string* missing) {
  std::ostringstream m;
  if (seen.images < images) m << " images (" << seen.images << " of " << images << ")";
  for (const std::string& n : nodes) {
    if (!seen.reliable_names.count(n)) m << " " << n << " (reliable reader)";
  }
  if (seen.best_effort_statuses == 0) m << " any status (best-effort reader)";
  *missing = m.str();
  return missing->empty();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: ros2_listen DOMAIN IMAGES NODE[,NODE...] TIMEOUT_S\n");
    return 2;
  }
  const int images = std::atoi(argv[2]);
  std::set<std::string> nodes;
  std::stringstream list(argv[3]);
  for (std::string n; std::getline(list, n, ',');) nodes.insert(n);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(std::atoi(argv[4]));
  setenv("CYCLONEDDS_URI", asparagus::ros2_interop::kCycloneConfig, 1);
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(std::atoi(argv[1])), nullptr, nullptr);
  if (participant < 0) {
    std::fprintf(stderr, "ros2_listen: no participant: %s\n", dds_strretcode(participant));
    return 1;
  }
  const dds_entity_t image = Reader(participant, &sensor_msgs_msg_dds__Image__desc, "rt/asparagus/ground_image",
                                    DDS_RELIABILITY_BEST_EFFORT);
  const dds_entity_t reliable = Reader(participant, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics",
                                       DDS_RELIABILITY_RELIABLE);
  const dds_entity_t best_effort = Reader(participant, &diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                                          "rt/diagnostics", DDS_RELIABILITY_BEST_EFFORT);
  Seen seen;
  std::string missing;
  while (!Complete(seen, images, nodes, &missing) && std::chrono::steady_clock::now() < deadline) {
    TakeAll<sensor_msgs_msg_dds__Image_>(image, [&](const auto& m) { PrintImage(m), ++seen.images; });
    TakeAll<diagnostic_msgs_msg_dds__DiagnosticArray_>(reliable, [&](const auto& m) { PrintStatuses(m, "reliable", seen); });
    TakeAll<diagnostic_msgs_msg_dds__DiagnosticArray_>(best_effort,
                                                       [&](const auto& m) { PrintStatuses(m, "best_effort", seen); });
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  dds_delete(participant);
  if (!missing.empty()) {
    std::printf("missing:%s\n", missing.c_str());
    return 1;
  }
  std::printf("complete\n");
  return 0;
}
