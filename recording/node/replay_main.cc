// replay: publishes a recording (recording/README.md): each topic through a raw writer
// (common/raw_dds.h) of its recorded DDS type and QoS, the bytes as recorded, at the recorded timing
// or a rate. A file that is not MCAP, is cut short or is corrupt is an error naming the offset and
// the reason (exit code 2); --recover plays the complete chunks of a cut file.
#include <cstdio>
#include <map>
#include <memory>

#include "common/command_line.h"
#include "common/node_main.h"
#include "common/raw_dds.h"
#include "recording/file_io.h"
#include "recording/replay.h"

namespace asparagus::recording {
namespace {

constexpr const char* kUsage =
    "usage: replay FILE.mcap... --profiles A.xml,B.xml [--domain N] [--rate X] [--loop]\n"
    "              [--start-offset S] [--topics LIST] [--wait-for-readers S] [--recover]\n"
    "Publishes the recording (the files of a split one in order) with its recorded timing, X times\n"
    "faster, from S seconds after its first message; --wait-for-readers waits up to S seconds for a\n"
    "reader of every topic first; --recover reads a file without its end (an interrupted recording).\n";

struct Args {
  std::vector<std::string> files;
  std::vector<std::string> profiles;
  std::vector<std::string> topics;
  uint32_t domain = 0;
  double rate = 1;
  bool loop = false;
  bool recover = false;
  double start_offset_s = 0;
  double wait_for_readers_s = 0;
};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.files = c.positional();
  if (a.files.empty()) throw UsageError("no recording given");
  ParseDdsOptions(c, &a.profiles, &a.domain);
  if (c.Has("--topics")) a.topics = SplitList(c.Text("--topics"));
  a.rate = c.Number("--rate", 1, 0);
  if (a.rate <= 0) throw UsageError("--rate must be > 0");
  a.start_offset_s = c.Number("--start-offset", 0, 0);
  a.wait_for_readers_s = c.Number("--wait-for-readers", 0, 0);
  a.loop = c.Has("--loop");
  a.recover = c.Has("--recover");
  return a;
}

class MonotonicClock : public ReplayClock {
 public:
  int64_t Now() override { return MonotonicNow(); }
  bool SleepUntil(int64_t t) override {
    const int64_t wait = t - MonotonicNow();
    return !(wait > 0 ? WaitForShutdown(std::chrono::nanoseconds(wait)) : ShutdownRequested());
  }
};

// A bad file: "FILE: offset N: reason", exit code 2.
class BadFile : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::vector<RecordingFile> OpenFiles(const Args& args, std::vector<std::unique_ptr<FileSource>>& sources) {
  std::vector<RecordingFile> files;
  for (const std::string& name : args.files) {
    try {
      sources.push_back(std::make_unique<FileSource>(name));
    } catch (const std::runtime_error& e) {
      throw BadFile(e.what());
    }
    RecordingFile f{name, sources.back().get(), {}};
    try {
      if (args.recover) {
        std::optional<mcap::FormatError> stopped;
        f.summary = mcap::RecoverSummary(*f.source, &stopped);
        if (stopped) {
          std::fprintf(stderr, "replay: %s: reading stops at %s; %zu complete chunks before it\n", name.c_str(),
                       stopped->what(), f.summary.chunks.size());
        }
      } else {
        f.summary = mcap::ReadSummary(*f.source);
      }
    } catch (const mcap::FormatError& e) {
      throw BadFile(name + ": " + e.what());
    }
    files.push_back(std::move(f));
  }
  return files;
}

int Run(const Args& args) {
  std::vector<std::unique_ptr<FileSource>> sources;
  const std::vector<RecordingFile> files = OpenFiles(args, sources);
  ReplayOptions options;
  options.loop = args.loop;
  options.start_offset_ns = FromSeconds(args.start_offset_s);
  options.topics = args.topics;
  std::map<std::string, ChannelInfo> topics;
  try {
    topics = ReplayTopics(files, args.topics);
  } catch (const std::invalid_argument& e) {
    throw BadFile(e.what());
  }
  dds::LoadProfiles(args.profiles);
  dds::Participant participant(args.domain, "replay");
  std::map<std::string, std::unique_ptr<dds::RawWriter>> writers;
  for (const auto& [topic, info] : topics) {
    writers[topic] = std::make_unique<dds::RawWriter>(participant, topic, info.dds_type, info.qos);
  }
  const TimeNs deadline = MonotonicNow() + FromSeconds(args.wait_for_readers_s);
  auto all_matched = [&] {
    for (const auto& [topic, w] : writers) {
      if (w->MatchedReaders() == 0) return false;
    }
    return true;
  };
  while (MonotonicNow() < deadline && !all_matched()) {
    if (WaitForShutdown(std::chrono::milliseconds(10))) return 130;
  }
  MonotonicClock clock;
  TimedPacer pacer(clock, args.rate);
  uint64_t refused = 0;
  ReplayResult result;
  try {
    result = Replay(files, options, pacer, [&](const std::string& topic, const mcap::Message& m) {
      if (!writers.at(topic)->Write(m.data, m.size)) ++refused;
    });
  } catch (const mcap::FormatError& e) {
    throw BadFile(std::string("during the replay: ") + e.what());
  }
  // Reliable readers get what is in flight before the writers go.
  for (const auto& [topic, w] : writers) w->get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  std::printf("replay: %llu messages on %zu topics, %d pass(es)%s; %llu refused by the middleware\n",
              static_cast<unsigned long long>(result.published), topics.size(), result.passes,
              result.stopped ? ", stopped" : "", static_cast<unsigned long long>(refused));
  return 0;
}

}  // namespace
}  // namespace asparagus::recording

int main(int argc, char** argv) {
  using namespace asparagus::recording;
  const asparagus::CommandSpec spec{
      {"--profiles", "--domain", "--rate", "--start-offset", "--topics", "--wait-for-readers"}, {"--loop", "--recover"}, true};
  return asparagus::RunCommand("replay", argc, argv, spec, kUsage, ParseArgs, [](const Args& args) {
        try {
          return Run(args);
        } catch (const BadFile& e) {
          std::fprintf(stderr, "replay: %s\n", e.what());
          return 2;
        }
      });
}
