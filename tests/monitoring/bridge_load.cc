// bridge_load: the bridge's throughput and CPU with the main job's topics at full rate (the figures
// of monitoring/README.md; a measurement, not a test). Starts asparagus_bridge, publishes for
// --seconds what the main job publishes per second (3 cameras x 55 Hz ground tiles of 1.15 MB, 75 %
// zeros; the 1000 x 800 ground image, hypotheses and 20 tracks at 55 Hz; progress of 6 nodes at
// 55 Hz; diagnostics of 6 nodes at 1 Hz), with --clients viewers subscribed to every topic and
// --stalled viewers that never read, then prints what each viewer received and the bridge's CPU.
//   bridge_load [--seconds 10] [--clients 1] [--stalled 0] [--domain 77]
#include <unistd.h>

#include <cstdio>
#include <exception>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/command_line.h"
#include "common/topic_catalogue.h"
#include "tests/monitoring/monitoring_support.h"

namespace asparagus::testing {
namespace {

struct Options {
  double seconds = 10;
  int clients = 1, stalled = 0;
  uint32_t domain = 77;
};

// utime + stime of a process, seconds.
double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string f;
  double ticks = 0;
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14 || i == 15) ticks += std::stod(f);
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

std::string SubscribeAll() {
  nlohmann::json subs = nlohmann::json::array();
  for (size_t i = 0; i < dds::TopicCatalogue().size(); ++i) subs.push_back({{"id", i}, {"channelId", i + 1}});
  return nlohmann::json{{"op", "subscribe"}, {"subscriptions", subs}}.dump();
}

class MainJobTraffic {
 public:
  explicit MainJobTraffic(uint32_t domain)
      : participant_(domain, "load"), tiles_(participant_), scene_(domain), diagnostics_(participant_, "load", "x") {
    tile_.region().width_px(1200);
    tile_.region().height_px(960);
    std::vector<uint8_t> data(1200 * 960, 0);
    std::mt19937 random(1);
    for (size_t i = 0; i < data.size(); i += 4) data[i] = static_cast<uint8_t>(random());
    tile_.data(std::move(data));
    for (int i = 0; i < 6; ++i) nodes_.push_back(std::make_unique<dds::ProgressPublisher>(participant_, "node" + std::to_string(i)));
  }
  // One trigger instant; `k` counts them.
  void Instant(int k) {
    for (const char* camera : {"cam0", "cam1", "cam2"}) {
      tile_.camera_id(camera);
      tile_.frame_index(static_cast<uint64_t>(k));
      tiles_.Write(tile_);
    }
    scene_.PublishInstant(k, 20);
    for (auto& n : nodes_) n->Publish(NodeProgress{});
    if (k % 55 == 0) {
      for (int i = 0; i < 6; ++i) diagnostics_.Publish(WallClockNow(), dds::Health::kOk, "ok", dds::DiagnosticValues().Add("k", int64_t{k}));
    }
  }

 private:
  dds::Participant participant_;
  dds::Writer<topics::GroundTiles> tiles_;
  ScenePublisher scene_;
  dds::DiagnosticsPublisher diagnostics_;
  std::vector<std::unique_ptr<dds::ProgressPublisher>> nodes_;
  asparagus_msgs::msg::GroundTile tile_;
};

int Run(const Options& o) {
  LoadSourceProfiles();
  TempDir dir;
  Bridge bridge(o.domain, dir.path() + "/bridge.log");
  if (bridge.port() == 0) throw std::runtime_error("the bridge did not start");
  MainJobTraffic traffic(o.domain);
  std::vector<std::unique_ptr<FoxgloveClient>> clients;
  std::vector<std::unique_ptr<StalledClient>> stalled;
  for (int i = 0; i < o.clients; ++i) {
    clients.push_back(std::make_unique<FoxgloveClient>(bridge.port(), false));
    WaitUntil([&] { return clients.back()->Texts().size() >= 2; }, std::chrono::seconds(5));
    clients.back()->SendText(SubscribeAll());
  }
  for (int i = 0; i < o.stalled; ++i) stalled.push_back(std::make_unique<StalledClient>(bridge.port(), SubscribeAll()));
  std::this_thread::sleep_for(std::chrono::seconds(2));  // discovery and the readers the subscriptions create
  const pid_t pid = bridge.process().pid();
  std::vector<std::map<uint32_t, size_t>> before;
  for (auto& c : clients) before.push_back(c->CountsBySubscription());
  const double cpu0 = CpuSeconds(pid);
  const auto start = std::chrono::steady_clock::now();
  const int instants = static_cast<int>(o.seconds * 55);
  double rss_max = 0;
  for (int k = 0; k < instants; ++k) {
    traffic.Instant(k);
    rss_max = std::max(rss_max, ResidentMb(pid));
    std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<int64_t>((k + 1) * 1e6 / 55)));
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu = CpuSeconds(pid) - cpu0;
  std::this_thread::sleep_for(std::chrono::seconds(1));  // what was sent in the last instants arrives
  const double per_instant_mb = (3 * 1.152 + 0.8);
  std::printf("published %d instants in %.1f s: %.0f messages/s, %.1f MB/s\n", instants, wall,
              instants * (3 + 3 + 6) / wall + 6.0, instants * per_instant_mb / wall);
  const auto& catalogue = dds::TopicCatalogue();
  for (size_t i = 0; i < clients.size(); ++i) {
    std::printf("viewer %zu received per second:", i);
    for (const auto& [id, n] : clients[i]->CountsBySubscription()) {
      const std::string& topic = catalogue[id].name;
      std::printf(" %s %.1f", topic.substr(topic.rfind('/') + 1).c_str(), (n - before[i][id]) / wall);
    }
    std::printf("\n");
  }
  const nlohmann::json state = nlohmann::json::parse(HttpGet(bridge.port(), "/state.json").second);
  for (const auto& n : state["nodes"]) {
    if (n["name"] == "asparagus_bridge") std::printf("bridge's drops: %s\n", n["drops"].dump().c_str());
  }
  std::printf("bridge CPU %.2f s over %.1f s (%.0f %% of one core), resident memory max %.0f MB\n", cpu, wall,
              100 * cpu / wall, rss_max);
  return 0;
}

}  // namespace
}  // namespace asparagus::testing

int main(int argc, char** argv) {
  using asparagus::CommandLine;
  const char* usage = "usage: bridge_load [--seconds S] [--clients N] [--stalled N] [--domain D]\n";
  const asparagus::CommandSpec spec{{"--seconds", "--clients", "--stalled", "--domain"}};
  return asparagus::RunCommand("bridge_load", argc, argv, spec, usage, [](const CommandLine& c) {
    asparagus::testing::Options o;
    o.seconds = c.Number("--seconds", o.seconds, 0);
    o.clients = static_cast<int>(c.Integer("--clients", o.clients, 0));
    o.stalled = static_cast<int>(c.Integer("--stalled", o.stalled, 0));
    o.domain = static_cast<uint32_t>(c.Integer("--domain", o.domain, 0));
    return o;
  }, asparagus::testing::Run);
}
