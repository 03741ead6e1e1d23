// asparagus_bridge: the system's topics live, for Foxglove / Lichtblick (the Foxglove WebSocket
// protocol, every topic of the catalogue with its omgidl schema, cdr encoding) and for a person on
// the harvester (the page of monitoring/web/, polling /state.json). monitoring/README.md.
#include <opencv2/imgcodecs.hpp>


#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "common/command_line.h"
#include "common/contract_msgs.h"
#include "common/diagnostics.h"
#include "common/msg_conversions.h"
#include "common/progress.h"
#include "common/node_main.h"
#include "common/raw_dds.h"
#include "common/rig.h"
#include "common/topic_catalogue.h"
#include "monitoring/decode.h"
#include "monitoring/node/ws_server.h"
#include "monitoring/page_model.h"

namespace asparagus::monitoring {
namespace {

constexpr const char* kComponent = "asparagus_bridge";
constexpr const char* kUsage =
    "usage: asparagus_bridge --profiles A.xml,B.xml [--domain N] [--port 8765] [--address 0.0.0.0]\n"
    "                        [--rig rig.pbtxt] [--web-root DIR] [--client-queue-mb 16]\n"
    "Serves every topic over the Foxglove WebSocket protocol (ws://ADDRESS:PORT, foxglove.websocket.v1)\n"
    "and the live page (http://ADDRESS:PORT/) until Ctrl-C. --rig draws the overlays on the ground image.\n";

struct Args {
  std::vector<std::string> profiles;
  uint32_t domain = 0;
  WsServerOptions server;
  std::string rig, web_root = ASPARAGUS_WEB_ROOT;
};

Args ParseArgs(const CommandLine& c) {
  Args a;
  ParseDdsOptions(c, &a.profiles, &a.domain);
  const double port = c.Number("--port", 8765, 0);
  if (port > 65535 || port != static_cast<int>(port)) throw UsageError("--port must be 0..65535");
  a.server.port = static_cast<uint16_t>(port);
  a.server.address = c.Text("--address", a.server.address);
  a.server.client_queue_bytes = static_cast<size_t>(c.Number("--client-queue-mb", 16, 0.001) * 1e6);
  a.rig = c.Text("--rig", a.rig);
  a.web_root = c.Text("--web-root", a.web_root);
  return a;
}

// The topics the page draws, read whether or not a viewer subscribes.
const std::set<std::string>& PageTopics() {
  static const std::set<std::string> topics = {topics::GroundImage::kName, topics::Hypotheses::kName,
                                               topics::Tracks::kName,      topics::HarvestTargets::kName,
                                               topics::Diagnostics::kName, topics::Progress::kName};
  return topics;
}

std::optional<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The model behind the page, fed from the DDS threads, read by the server's thread.
class Page {
 public:
  Page(PageOptions options, std::vector<std::string> topics) : model_(std::move(options), std::move(topics)) {}

  // Updates the model from a sample of a page topic; false with *problem when it is malformed.
  bool Take(const std::string& topic, const dds::RawSample& s, const dds::RawSampleInfo& info, std::string* problem);
  void Malformed(const std::string& topic, const std::string& problem) {
    std::lock_guard<std::mutex> lock(mutex_);
    model_.topics().OnMalformed(WallClockNow(), topic, problem);
  }
  void Received(const std::string& topic) {
    std::lock_guard<std::mutex> lock(mutex_);
    model_.topics().OnSample(WallClockNow(), topic);
  }
  void Discovery(const std::vector<dds::DiscoveredWriter>& writers);
  std::string StateJson() {
    std::lock_guard<std::mutex> lock(mutex_);
    return model_.StateJson(WallClockNow());
  }
  std::optional<std::string> ImagePng();

 private:
  std::mutex mutex_;
  PageModel model_;
  std::mutex png_mutex_;
  uint64_t png_id_ = 0;
  std::string png_;
};

bool Page::Take(const std::string& topic, const dds::RawSample& s, const dds::RawSampleInfo& info, std::string* problem) {
  const TimeNs now = WallClockNow();
  const WriterGuid& writer = info.writer_guid;
  if (topic == topics::GroundImage::kName) {
    auto m = Decode<topics::GroundImage::PubSubType>(s.bytes, problem);
    if (!m) return false;
    if (auto p = ImageProblem(*m)) return *problem = *p, false;
    if (m->encoding() != "mono8") return *problem = "encoding " + m->encoding() + " (the page draws mono8)", false;
    cv::Mat image(static_cast<int>(m->height()), static_cast<int>(m->width()), CV_8UC1, m->data().data(), m->step());
    std::lock_guard<std::mutex> lock(mutex_);
    model_.OnImage(now, FromMsgTime(m->header().stamp()), image.clone());
  } else if (topic == topics::Hypotheses::kName) {
    auto m = Decode<topics::Hypotheses::PubSubType>(s.bytes, problem);
    if (!m) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    model_.OnHypotheses(now, FromMsg(*m));
  } else if (topic == topics::Tracks::kName) {
    auto m = Decode<topics::Tracks::PubSubType>(s.bytes, problem);
    if (!m) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    model_.OnTracks(now, FromMsg(*m));
  } else if (topic == topics::HarvestTargets::kName) {
    auto m = Decode<topics::HarvestTargets::PubSubType>(s.bytes, problem);
    if (!m) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    model_.OnTarget(now, FromMsg(*m));
  } else if (topic == topics::Diagnostics::kName) {
    auto m = Decode<topics::Diagnostics::PubSubType>(s.bytes, problem);
    if (!m) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    for (const StatusReport& r : ToStatusReports(*m)) model_.nodes().OnStatus(now, r, writer);
  } else if (topic == topics::Progress::kName) {
    auto m = Decode<topics::Progress::PubSubType>(s.bytes, problem);
    if (!m) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    model_.nodes().OnProgress(now, m->node(), dds::FromMsg(*m), writer);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  model_.topics().OnSample(now, topic);
  return true;
}

void Page::Discovery(const std::vector<dds::DiscoveredWriter>& writers) {
  std::map<std::string, int> counts;
  std::set<WriterGuid> present;
  for (const dds::DiscoveredWriter& w : writers) {
    ++counts[w.topic];
    present.insert(w.guid);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  for (const dds::CatalogueTopic& t : dds::TopicCatalogue()) model_.topics().SetWriters(t.name, counts[t.name]);
  model_.nodes().SetPresentWriters(WallClockNow(), present);
}

// PNG of the latest image, encoded once per image (outside the model's lock).
std::optional<std::string> Page::ImagePng() {
  std::optional<std::pair<uint64_t, cv::Mat>> latest;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    latest = model_.LatestImage();
  }
  if (!latest) return std::nullopt;
  std::lock_guard<std::mutex> lock(png_mutex_);
  if (latest->first != png_id_) {
    std::vector<uint8_t> png;
    cv::imencode(".png", latest->second, png, {cv::IMWRITE_PNG_COMPRESSION, 1});
    png_.assign(png.begin(), png.end());
    png_id_ = latest->first;
  }
  return png_;
}

std::optional<HttpResponse> ServeHttp(const std::string& resource, const std::string& web_root, Page& page) {
  const std::string path = resource.substr(0, resource.find('?'));
  if (path == "/state.json") return HttpResponse{200, "application/json", page.StateJson()};
  if (path == "/ground_image.png") {
    auto png = page.ImagePng();
    if (!png) return HttpResponse{404, "text/plain", "no ground image yet\n"};
    return HttpResponse{200, "image/png", std::move(*png)};
  }
  static const std::map<std::string, std::pair<std::string, std::string>> files = {
      {"/", {"index.html", "text/html; charset=utf-8"}},
      {"/index.html", {"index.html", "text/html; charset=utf-8"}},
      {"/page.js", {"page.js", "text/javascript; charset=utf-8"}},
      {"/page.css", {"page.css", "text/css; charset=utf-8"}}};
  const auto f = files.find(path);
  if (f == files.end()) return std::nullopt;
  auto body = ReadFile(web_root + "/" + f->second.first);
  if (!body) return HttpResponse{500, "text/plain", "cannot read " + web_root + "/" + f->second.first + "\n"};
  return HttpResponse{200, f->second.second, std::move(*body)};
}

std::vector<Channel> Channels() {
  std::vector<Channel> channels;
  for (const dds::CatalogueTopic& t : dds::TopicCatalogue()) {
    channels.push_back({static_cast<uint32_t>(channels.size() + 1), t.name, t.idl_type, t.idl_schema});
  }
  return channels;
}

// The DDS side: one raw reader per topic that the page draws or a viewer subscribes to.
class Readers {
 public:
  Readers(dds::Participant& participant, WsServer& server, Page& page)
      : participant_(participant), server_(server), page_(page) {}

  void Reconcile(const std::set<uint32_t>& subscribed);
  uint64_t Forwarded() const { return forwarded_.load(); }
  uint64_t ForwardedBytes() const { return forwarded_bytes_.load(); }

 private:
  void OnSample(uint32_t channel, const dds::CatalogueTopic& topic, dds::RawSample&& s, const dds::RawSampleInfo& info);

  dds::Participant& participant_;
  WsServer& server_;
  Page& page_;
  std::map<uint32_t, std::unique_ptr<dds::RawReader>> readers_;  // by channel id
  std::atomic<uint64_t> forwarded_{0}, forwarded_bytes_{0};
  Throttle throttle_{kNsPerSecond};
};

void Readers::Reconcile(const std::set<uint32_t>& subscribed) {
  const auto& catalogue = dds::TopicCatalogue();
  for (uint32_t id = 1; id <= catalogue.size(); ++id) {
    const dds::CatalogueTopic& t = catalogue[id - 1];
    const bool wanted = subscribed.count(id) > 0 || PageTopics().count(t.name) > 0;
    if (!wanted) {
      readers_.erase(id);
      continue;
    }
    if (readers_.count(id)) continue;
    EndpointQos qos = dds::WriterProfileQos(participant_, t.qos_profile);
    qos.depth = std::max(qos.depth, 16);  // only bridges the moment before the callback takes a sample
    readers_[id] = std::make_unique<dds::RawReader>(
        participant_, t.name, t.dds_type, qos,
        [this, id, &t](dds::RawSample&& s, const dds::RawSampleInfo& info) { OnSample(id, t, std::move(s), info); });
  }
}

void Readers::OnSample(uint32_t channel, const dds::CatalogueTopic& topic, dds::RawSample&& s,
                       const dds::RawSampleInfo& info) {
  std::string problem;
  const bool page_topic = PageTopics().count(topic.name) > 0;
  const bool ok = page_topic ? page_.Take(topic.name, s, info, &problem) : DecodesAsTopic(topic.name, s.bytes, &problem);
  if (!ok) {
    page_.Malformed(topic.name, problem);
    uint64_t held = 0;
    if (throttle_.Allow(MonotonicNow(), &held)) {
      const std::string text = topic.name + ": a sample does not decode as " + topic.idl_type + " (" + problem +
                               "); not forwarded (" + std::to_string(held) + " more not shown)";
      LogWarn(kComponent, text);
      server_.Broadcast(StatusLevel::kWarning, text);
    }
    return;
  }
  if (!page_topic) page_.Received(topic.name);
  const TimeNs received = info.reception_time_ns > 0 ? info.reception_time_ns : WallClockNow();
  server_.Publish(channel, received, s.bytes.data(), s.bytes.size());
  forwarded_.fetch_add(1);
  forwarded_bytes_.fetch_add(s.bytes.size());
}

// Tells the viewers of a topic that lost its last writer, or that they subscribe to one with none.
void ReportWriterless(WsServer& server, const std::vector<dds::DiscoveredWriter>& writers,
                      const std::set<uint32_t>& subscribed, std::set<std::string>* reported) {
  std::set<std::string> with_writer;
  for (const dds::DiscoveredWriter& w : writers) with_writer.insert(w.topic);
  const auto& catalogue = dds::TopicCatalogue();
  for (uint32_t id : subscribed) {
    const std::string& topic = catalogue[id - 1].name;
    if (with_writer.count(topic)) {
      reported->erase(topic);
    } else if (reported->insert(topic).second) {
      server.Broadcast(StatusLevel::kWarning, topic + ": no writer (no node publishes it now)");
    }
  }
}

int Run(const Args& args) {
  dds::LoadProfiles(args.profiles);
  PageOptions options;
  if (!args.rig.empty()) options.region = ToGroundGrid(LoadRig(args.rig).ground_region());
  std::vector<std::string> topic_names;
  for (const dds::CatalogueTopic& t : dds::TopicCatalogue()) topic_names.push_back(t.name);
  Page page(options, topic_names);
  WsServer server(args.server, Channels(),
                  [&](const std::string& resource) { return ServeHttp(resource, args.web_root, page); });
  server.Start();
  std::printf("asparagus_bridge: Foxglove WebSocket ws://%s:%u (%s), page http://%s:%u/\n", args.server.address.c_str(),
              server.port(), kFoxgloveSubprotocol, args.server.address.c_str(), server.port());
  std::fflush(stdout);
  dds::WriterDiscovery discovery;
  dds::Participant participant(args.domain, "asparagus_bridge", &discovery);
  // Its own participant: the bridge reads rt/diagnostics raw.
  dds::Participant reporting(args.domain, "asparagus_bridge_diagnostics");
  dds::DiagnosticsPublisher diagnostics(reporting, kComponent, "port " + std::to_string(server.port()));
  Readers readers(participant, server, page);
  std::set<std::string> writerless;
  TimeNs last_report = MonotonicNow();
  uint64_t last_bytes = 0;
  double last_cpu_s = ToSeconds(ProcessCpuNow());
  while (!WaitForShutdown(std::chrono::milliseconds(100))) {
    const std::set<uint32_t> subscribed = server.SubscribedChannels();
    readers.Reconcile(subscribed);
    const std::vector<dds::DiscoveredWriter> writers = discovery.Writers();
    page.Discovery(writers);
    ReportWriterless(server, writers, subscribed, &writerless);
    if (MonotonicNow() - last_report < kNsPerSecond) continue;
    const double seconds = ToSeconds(MonotonicNow() - last_report);
    last_report = MonotonicNow();
    const WsServerStats s = server.Stats();
    const double cpu_s = ToSeconds(ProcessCpuNow());
    dds::DiagnosticValues v;
    v.Add("port", static_cast<uint64_t>(server.port()))
        .Add("clients", static_cast<int64_t>(s.clients))
        .Add("forwarded", readers.Forwarded())
        .Add("forwarded_mb_s", (readers.ForwardedBytes() - last_bytes) / 1e6 / seconds)
        .Add("messages_sent", s.messages_sent)
        .Add("messages_dropped", s.messages_dropped)
        .Add("cpu_percent", 100 * (cpu_s - last_cpu_s) / seconds);
    last_bytes = readers.ForwardedBytes();
    last_cpu_s = cpu_s;
    diagnostics.Publish(WallClockNow(), dds::Health::kOk,
                        "serving port " + std::to_string(server.port()) + " to " + std::to_string(s.clients) + " client(s)",
                        v);
  }
  server.Stop();
  return 0;
}

}  // namespace
}  // namespace asparagus::monitoring

int main(int argc, char** argv) {
  using namespace asparagus::monitoring;
  const asparagus::CommandSpec spec{
      {"--profiles", "--domain", "--port", "--address", "--rig", "--web-root", "--client-queue-mb"}};
  return asparagus::RunCommand("asparagus_bridge", argc, argv, spec, kUsage, ParseArgs, Run);
}
