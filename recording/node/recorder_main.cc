// recorder: records topics of a running system to MCAP (recording/README.md). Writers are found
// through discovery as they appear; each topic is read raw (common/raw_dds.h) with the QoS its
// writers offer and recorded with its IDL schema and QoS (common/topic_catalogue.h). Counts go out
// on rt/diagnostics every second and in a summary at the end.
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "common/command_line.h"
#include "common/diagnostics.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/raw_dds.h"
#include "common/topic_catalogue.h"
#include "recording/file_io.h"
#include "recording/recorder.h"

namespace asparagus::recording {
namespace {

constexpr const char* kComponent = "recorder";
constexpr const char* kUsage =
    "usage: recorder --out FILE.mcap --profiles A.xml,B.xml [--domain N] [--topics LIST]\n"
    "                [--compression zstd|lz4|none] [--split-size-mb N] [--split-duration-s S]\n"
    "                [--chunk-size-mb N] [--queue-mb N] [--ready-when TOPIC[=N],...]\n"
    "Records the topics of LIST (names or prefixes ending in '*'; default rt/asparagus/*,rt/diagnostics)\n"
    "as their writers appear, until Ctrl-C. Split files are FILE_000.mcap, FILE_001.mcap, ...\n"
    "--ready-when: reports on rt/asparagus/progress (node \"recorder\") once each TOPIC is recorded\n"
    "from N writers (default 1), for a lockstep trigger source or replay to wait for.\n";

struct Args {
  std::string out;
  std::vector<std::string> profiles;
  std::vector<std::string> topics = {"rt/asparagus/*", "rt/diagnostics"};
  uint32_t domain = 0;
  RecorderOptions options;
  std::map<std::string, int> ready_when;  // topic -> writers
};

// "a,b=3" -> {a: 1, b: 3}.
std::map<std::string, int> ParseReadyWhen(const std::string& text) {
  std::map<std::string, int> ready;
  for (const std::string& item : SplitList(text)) {
    const size_t eq = item.find('=');
    const std::string topic = item.substr(0, eq);
    const std::string count = eq == std::string::npos ? "1" : item.substr(eq + 1);
    if (topic.empty() || count.empty() || count.size() > 3 || count.find_first_not_of("0123456789") != std::string::npos ||
        std::stoi(count) < 1) {
      throw UsageError("--ready-when: '" + item + "' is not TOPIC or TOPIC=N with N >= 1");
    }
    ready[topic] = std::stoi(count);
  }
  return ready;
}

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.out = c.Required("--out");
  ParseDdsOptions(c, &a.profiles, &a.domain);
  if (c.Has("--topics")) a.topics = SplitList(c.Text("--topics"));
  if (c.Has("--compression")) {
    const auto compression = mcap::ParseCompression(c.Text("--compression"));
    if (!compression) throw UsageError("--compression must be zstd, lz4 or none");
    a.options.writer.compression = *compression;
  }
  a.options.split_size_bytes = static_cast<uint64_t>(c.Number("--split-size-mb", 0, 0) * 1e6);
  a.options.split_duration_ns = FromSeconds(c.Number("--split-duration-s", 0, 0));
  a.options.writer.chunk_size_bytes = static_cast<uint64_t>(c.Number("--chunk-size-mb", 4, 0.001) * 1e6);
  a.options.queue_limit_bytes = static_cast<uint64_t>(c.Number("--queue-mb", 1024, 1) * 1e6);
  if (c.Has("--ready-when")) a.ready_when = ParseReadyWhen(c.Text("--ready-when"));
  for (const auto& [topic, writers] : a.ready_when) {
    if (!TopicMatches(a.topics, topic)) throw UsageError("--ready-when: " + topic + " is not among the --topics recorded");
  }
  return a;
}

// What is recorded of a topic first seen with `writer`: its catalogue entry when the type matches
// (schema, and the history of its writer profile, which discovery does not carry), else no schema.
TopicToRecord Describe(dds::Participant& participant, const dds::DiscoveredWriter& writer) {
  TopicToRecord t;
  t.topic = writer.topic;
  t.channel.dds_type = writer.type_name;
  t.channel.qos = writer.qos;
  const dds::CatalogueTopic* known = dds::FindCatalogueTopic(writer.topic);
  if (known != nullptr && known->dds_type == writer.type_name) {
    const EndpointQos profile = dds::WriterProfileQos(participant, known->qos_profile);
    t.channel.qos.history = profile.history;
    t.channel.qos.depth = profile.depth;
    t.channel.qos_profile = known->qos_profile;
    t.schema_name = known->idl_type;
    t.schema_text = known->idl_schema;
  } else {
    LogWarn(kComponent, writer.topic, " (", writer.type_name, ") is not in the topic catalogue: recorded without a schema");
  }
  return t;
}

class Session {
 public:
  Session(const Args& args, dds::Participant& participant, Recorder& recorder)
      : args_(args), participant_(participant), recorder_(recorder) {}

  // Subscribes to the topics of the writers discovered since the last call.
  void Subscribe(const std::vector<dds::DiscoveredWriter>& writers) {
    for (const dds::DiscoveredWriter& w : writers) {
      if (!TopicMatches(args_.topics, w.topic)) continue;
      const auto known = described_.find(w.topic);
      if (known != described_.end()) {
        // The topic's reader matches this writer unless its type or QoS is weaker than the first's.
        const ChannelInfo& c = known->second.channel;
        if (c.dds_type != w.type_name) {
          LogWarn(kComponent, w.topic, ": a writer of type ", w.type_name, " (recording ", c.dds_type, ") is not recorded");
        } else if (w.qos.reliability < c.qos.reliability || w.qos.durability < c.qos.durability) {
          LogWarn(kComponent, w.topic, ": a writer offers ", ToString(w.qos.reliability), " ", ToString(w.qos.durability),
                  ", less than the recorded ", ToString(c.qos.reliability), " ", ToString(c.qos.durability),
                  ": it is not recorded");
        }
        continue;
      }
      TopicToRecord t = Describe(participant_, w);
      const int id = recorder_.AddTopic(t);
      EndpointQos reader_qos = t.channel.qos;
      reader_qos.history = EndpointQos::History::kKeepLast;
      reader_qos.depth = std::max(reader_qos.depth, kMinReaderDepth);
      readers_.push_back(std::make_unique<dds::RawReader>(
          participant_, w.topic, w.type_name, reader_qos, [this, id](dds::RawSample&& s, const dds::RawSampleInfo& info) {
            RecordedSample r;
            r.topic = id;
            r.writer_guid = info.writer_guid;
            r.writer_sequence = info.sequence_number;
            r.log_time_ns = info.reception_time_ns > 0 ? info.reception_time_ns : WallClockNow();
            r.publish_time_ns = info.source_time_ns;
            r.bytes = std::move(s.bytes);
            recorder_.Offer(std::move(r));
          }));
      LogInfo(kComponent, "recording ", w.topic, " (", w.type_name, ", ", ToString(t.channel.qos.reliability), ", ",
              ToString(t.channel.qos.durability), ")");
      reader_of_topic_[w.topic] = readers_.back().get();
      described_.emplace(w.topic, std::move(t));
    }
  }
  // Every topic of `ready` is recorded from at least its number of writers.
  bool Recording(const std::map<std::string, int>& ready) const {
    for (const auto& [topic, writers] : ready) {
      const auto it = reader_of_topic_.find(topic);
      if (it == reader_of_topic_.end() || it->second->MatchedWriters() < writers) return false;
    }
    return true;
  }
  void StopReading() {
    reader_of_topic_.clear();
    readers_.clear();
  }
  uint64_t LostSamples() const {
    uint64_t n = 0;
    for (const auto& r : readers_) n += r->LostSamples();
    return n;
  }

 private:
  // The reader's own history only bridges the moment before its callback takes a sample.
  static constexpr int32_t kMinReaderDepth = 16;
  const Args& args_;
  dds::Participant& participant_;
  Recorder& recorder_;
  std::map<std::string, TopicToRecord> described_;
  std::vector<std::unique_ptr<dds::RawReader>> readers_;
  std::map<std::string, const dds::RawReader*> reader_of_topic_;
};

dds::DiagnosticValues Figures(const RecorderStats& s, uint64_t lost, double write_mb_s) {
  uint64_t written = 0, dropped = 0, missed = 0;
  dds::DiagnosticValues v;
  for (const TopicCounts& t : s.topics) {
    written += t.written;
    dropped += t.dropped;
    missed += t.missed;
    const std::string name = t.topic.substr(t.topic.rfind('/') + 1);
    v.Add(name + "_written", t.written).Add(name + "_dropped", t.dropped).Add(name + "_missed", t.missed);
  }
  v.Add("topics", static_cast<uint64_t>(s.topics.size()))
      .Add("messages_written", written)
      .Add("dropped", dropped)
      .Add("missed", missed)
      .Add("lost", lost)
      .Add("files", static_cast<int64_t>(s.files))
      .Add("bytes_written", s.bytes_written)
      .Add("write_mb_s", write_mb_s)
      .Add("queue_mb", s.queue_bytes / 1e6)
      .Add("queue_mb_max", s.queue_bytes_max / 1e6);
  return v;
}

void PrintSummary(const std::string& first_file, const RecorderStats& s) {
  std::printf("recorder: %d file(s) from %s, %.1f MB\n", s.files, first_file.c_str(), s.bytes_written / 1e6);
  for (const TopicCounts& t : s.topics) {
    std::printf("  %-32s written %8llu  dropped %6llu  missed %6llu  %10.1f MB\n", t.topic.c_str(),
                static_cast<unsigned long long>(t.written), static_cast<unsigned long long>(t.dropped),
                static_cast<unsigned long long>(t.missed), t.bytes / 1e6);
  }
}

int Run(const Args& args) {
  bool split = args.options.split_size_bytes != 0 || args.options.split_duration_ns != 0;
  const std::filesystem::path parent = std::filesystem::path(args.out).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  // A recorder restarted after a crash goes on in new files: the ones there hold what it recorded.
  const int first_file = FirstFreeIndex(args.out, &split, [](const std::string& f) { return std::filesystem::exists(f); });
  const std::string first_path = SplitFileName(args.out, split, first_file);
  if (first_file > 0) {
    LogWarn(kComponent, args.out, " exists (a recording before a restart, or an earlier run's): kept, this one goes on in ",
            first_path);
  }
  dds::LoadProfiles(args.profiles);
  std::mutex mutex;
  std::vector<dds::DiscoveredWriter> discovered;
  dds::WriterDiscovery discovery([&](const dds::DiscoveredWriter& w) {
    std::lock_guard<std::mutex> lock(mutex);
    discovered.push_back(w);
  });
  dds::Participant participant(args.domain, "recorder", &discovery);
  Recorder recorder(args.options, [&](int index) {
    const std::string path = SplitFileName(args.out, split, first_file + index);
    LogInfo(kComponent, "writing ", path);
    return std::make_unique<FileSink>(path);
  });
  // Its own participant: the recording one reads rt/diagnostics raw (and records these reports).
  dds::Participant reporting(args.domain, "recorder_diagnostics");
  dds::DiagnosticsPublisher diagnostics(reporting, "recorder", args.out);
  dds::ProgressPublisher progress(reporting, "recorder");
  bool ready_reported = args.ready_when.empty();
  Session session(args, participant, recorder);
  TimeNs last_report = MonotonicNow();
  uint64_t last_bytes = 0;
  while (!WaitForShutdown(std::chrono::milliseconds(50))) {
    std::vector<dds::DiscoveredWriter> batch;
    {
      std::lock_guard<std::mutex> lock(mutex);
      batch.swap(discovered);
    }
    session.Subscribe(batch);
    if (recorder.Error()) break;
    if (!ready_reported && session.Recording(args.ready_when)) {
      progress.Publish(NodeProgress{});
      ready_reported = true;
      LogInfo(kComponent, "recording every topic of --ready-when");
    }
    if (MonotonicNow() - last_report < kNsPerSecond) continue;
    recorder.Tick(WallClockNow());
    const RecorderStats s = recorder.Stats();
    const double seconds = ToSeconds(MonotonicNow() - last_report);
    last_report = MonotonicNow();
    const dds::DiagnosticValues v = Figures(s, session.LostSamples(), (s.bytes_written - last_bytes) / 1e6 / seconds);
    last_bytes = s.bytes_written;
    uint64_t losses = 0;
    for (const TopicCounts& t : s.topics) losses += t.dropped + t.missed;
    diagnostics.Publish(WallClockNow(), losses ? dds::Health::kWarn : dds::Health::kOk,
                        losses ? "recording, with losses" : "recording", v);
  }
  session.StopReading();
  recorder.Stop();
  const RecorderStats s = recorder.Stats();
  if (const auto error = recorder.Error()) {
    diagnostics.Publish(WallClockNow(), dds::Health::kError, "stopped: " + *error, Figures(s, session.LostSamples(), 0));
    PrintSummary(first_path, s);
    std::fprintf(stderr, "recorder: recording stopped: %s\n", error->c_str());
    return 1;
  }
  PrintSummary(first_path, s);
  return 0;
}

}  // namespace
}  // namespace asparagus::recording

int main(int argc, char** argv) {
  using namespace asparagus::recording;
  const asparagus::CommandSpec spec{{"--out", "--profiles", "--domain", "--topics", "--compression", "--split-size-mb",
                                     "--split-duration-s", "--chunk-size-mb", "--queue-mb", "--ready-when"}};
  return asparagus::RunCommand("recorder", argc, argv, spec, kUsage, ParseArgs, Run);
}
