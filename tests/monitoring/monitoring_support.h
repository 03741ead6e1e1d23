// What the monitoring tests share: a scene published on real DDS writers (the topics the bridge
// and the page draw, as the nodes would send them), the bridge as a child process, plain HTTP GETs
// and a Foxglove WebSocket client.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/diagnostics.h"
#include "common/dds.h"
#include "common/progress.h"
#include "common/raw_dds.h"
#include "common/topics.h"
#include "tests/support/test_support.h"

namespace asparagus::testing {

inline const std::string kProfiles =
    std::string(ASPARAGUS_SOURCE_DIR) + "/deploy/dds/qos.xml," + ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml";
inline const std::string kRig = std::string(ASPARAGUS_SOURCE_DIR) + "/deploy/config/rig.pbtxt";

// A node as the monitors see it: its own participant, diagnostics and progress writers.
class FakeNode {
 public:
  FakeNode(uint32_t domain, const std::string& name);
  void Report(dds::Health level, const std::string& message, const dds::DiagnosticValues& values);
  void Progress(TimeNs stamp);
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  dds::Participant participant_;
  dds::DiagnosticsPublisher diagnostics_;
  dds::ProgressPublisher progress_;
  uint64_t instants_ = 0;
};

// The pipeline's outputs of instant k: a ground image of deploy/config/rig.pbtxt's region (1000 x
// 800, pixel (u, v) = (u + v + k) % 256), one hypothesis, `tracks` tracks (ids 100 + i, decided
// harvest once k >= 5) and, at k = 5, a harvest target of track 100.
class ScenePublisher {
 public:
  explicit ScenePublisher(uint32_t domain);
  void PublishInstant(int k, int tracks = 2);
  int MatchedReaders() const;  // of the image writer

 private:
  dds::Participant participant_;
  dds::Writer<topics::GroundImage> image_;
  dds::Writer<topics::Hypotheses> hypotheses_;
  dds::Writer<topics::Tracks> tracks_;
  dds::Writer<topics::HarvestTargets> targets_;
};

// Calls `body` every `period` on a thread until stopped (or destroyed).
class Repeat {
 public:
  Repeat(std::chrono::milliseconds period, std::function<void(int)> body);
  ~Repeat() { Stop(); }
  void Stop();

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The bridge on a free port, its log in `log`; port() once it serves.
class Bridge {
 public:
  Bridge(uint32_t domain, const std::string& log, const std::vector<std::string>& extra = {});
  uint16_t port() const { return port_; }
  ChildProcess& process() { return process_; }

 private:
  ChildProcess process_;
  uint16_t port_ = 0;
};

// GET http://127.0.0.1:port/path: (status, body); status 0 when it could not connect.
std::pair<int, std::string> HttpGet(uint16_t port, const std::string& path);

// A Foxglove WebSocket client (websocketpp): text messages as JSON strings, binary frames as bytes.
class FoxgloveClient {
 public:
  // `keep_binaries` false: binary frames are only counted, by subscription id (for load tests).
  explicit FoxgloveClient(uint16_t port, bool keep_binaries = true);
  ~FoxgloveClient();
  void SendText(const std::string& text);
  std::vector<std::string> Texts();
  std::vector<std::string> Binaries();
  size_t BinaryCount() const { return binary_count_.load(); }
  std::map<uint32_t, size_t> CountsBySubscription();
  bool Open() const { return open_.load(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> open_{false};
  std::atomic<size_t> binary_count_{0};
};

// A client that completes the WebSocket handshake, sends `subscribe_json` and then never reads
// (its receive buffer is small): the slow viewer.
class StalledClient {
 public:
  StalledClient(uint16_t port, const std::string& subscribe_json);
  ~StalledClient();

 private:
  int fd_ = -1;
};

// The process's resident memory, MB (from /proc/PID/status).
double ResidentMb(pid_t pid);

}  // namespace asparagus::testing
