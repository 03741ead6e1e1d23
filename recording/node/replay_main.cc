// replay: publishes a recording (recording/README.md): each recorded writer of a topic through a
// raw writer (common/raw_dds.h) of its recorded DDS type and QoS, the bytes as recorded, at the
// recorded timing or a rate, or in lockstep with the processes it feeds (recording/lockstep_replay.h,
// their progress read here). A file that is not MCAP, is cut short or is corrupt is an error naming
// the offset and the reason (exit code 2); --recover plays the complete chunks of a cut file.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include <condition_variable>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>

#include "common/command_line.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/msg_conversions.h"
#include "common/node_main.h"
#include "common/progress.h"
#include "common/raw_dds.h"
#include "common/topics.h"
#include "recording/file_io.h"
#include "recording/lockstep_replay.h"
#include "recording/replay.h"

namespace asparagus::recording {
namespace {

// How long the end waits, for all writers together, for reliable readers to acknowledge what is in
// flight (a reader that lost a datagram gets it again only from a writer that still lives).
constexpr TimeNs kAcknowledgmentWaitNs = 5 * kNsPerSecond;

constexpr const char* kUsage =
    "usage: replay FILE.mcap... --profiles A.xml,B.xml [--domain N] [--rate X] [--loop]\n"
    "              [--start-offset S] [--topics LIST] [--wait-for-readers S] [--recover]\n"
    "              [--pace realtime|lockstep] [--lockstep-nodes LIST] [--lockstep-wait LIST]\n"
    "              [--lockstep-odometry NAME] [--stall-timeout-s S]\n"
    "Publishes the recording (the files of a split one in order) with its recorded timing, X times\n"
    "faster, from S seconds after its first message; --wait-for-readers waits up to S seconds for a\n"
    "reader of every topic first; --recover reads a file without its end (an interrupted recording).\n"
    "--pace lockstep publishes each trigger instant once the processes of --lockstep-nodes (default\n"
    "fusion_node,tracker_node) have finished the one before, and ends once they finished the last;\n"
    "the processes of --lockstep-wait (a recorder) need only be up before the first message;\n"
    "odometry samples go with the instant whose recorded progress of --lockstep-odometry (default\n"
    "sim_odometry; 'none': in recorded order) counts them;\n"
    "waiting longer than --stall-timeout-s (default 60) for them is an error (exit code 1).\n";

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
  bool lockstep = false;
  std::vector<std::string> lockstep_nodes;
  std::vector<std::string> lockstep_wait;
  std::string lockstep_odometry = "sim_odometry";
  double stall_timeout_s = 60;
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
  const std::string pace = c.Has("--pace") ? c.Text("--pace") : "realtime";
  if (pace != "realtime" && pace != "lockstep") throw UsageError("--pace must be realtime or lockstep, got '" + pace + "'");
  a.lockstep = pace == "lockstep";
  a.lockstep_nodes = SplitList(c.Has("--lockstep-nodes") ? c.Text("--lockstep-nodes") : "fusion_node,tracker_node");
  if (a.lockstep_nodes.empty()) throw UsageError("--lockstep-nodes names no process");
  if (c.Has("--lockstep-wait")) a.lockstep_wait = SplitList(c.Text("--lockstep-wait"));
  if (c.Has("--lockstep-odometry")) a.lockstep_odometry = c.Text("--lockstep-odometry");
  if (a.lockstep_odometry == "none") a.lockstep_odometry.clear();
  a.stall_timeout_s = c.Number("--stall-timeout-s", 60, 0.001);
  if (a.lockstep) {
    // A lockstep run's processes count what they took from the start: a part or a second pass of
    // the recording would leave them waiting for the rest.
    for (const char* o : {"--rate", "--start-offset"}) {
      if (c.Has(o)) throw UsageError(std::string(o) + " does not go with --pace lockstep");
    }
    if (a.loop) throw UsageError("--loop does not go with --pace lockstep");
  }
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

// Reads the message's bytes as `T` (a type of the system, or its leading std_msgs/Header); false
// when they are not one.
template <class T>
bool Decode(const ReplayMessage& m, T& out) {
  eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(const_cast<uint8_t*>(m.message.data)), m.message.size);
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  try {
    cdr.read_encapsulation();
    out.deserialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;
  }
  return true;
}

// What the lockstep schedule needs of a message: its header, read with the message's own type.
MessageFacts Facts(const ReplayMessage& m) {
  MessageFacts f;
  f.sequence = m.message.sequence;
  bool read = true;
  if (m.topic == topics::Progress::kName) {
    asparagus_msgs::msg::Progress p;
    read = Decode(m, p);
    f.stamp = FromMsgTime(p.header().stamp());
    f.progress_node = p.node();
  } else if (m.topic == topics::Calibration::kName) {
    asparagus_msgs::msg::RigCalibration msg;
    read = Decode(m, msg);
    // Refused here as every node refuses it: otherwise the schedule would wait for a version that
    // no node will hold.
    if (read) {
      try {
        const RigCalibration c = FromMsg(msg);
        f.calibration_version = c.version;
        f.calibration_apply_from_ns = c.apply_from_ns;
      } catch (const std::invalid_argument& e) {
        throw BadFile(m.topic + ": the message of log time " + std::to_string(m.message.log_time_ns) + ": " + e.what());
      }
    }
  } else if (IsInstantTopic(m.topic) || m.topic == topics::Odometry::kName) {
    std_msgs::msg::Header h;  // the first field of every type of the system
    read = Decode(m, h);
    f.stamp = FromMsgTime(h.stamp());
  }
  if (!read) {
    throw BadFile(m.topic + ": the message of log time " + std::to_string(m.message.log_time_ns) +
                  " cannot be read as its type");
  }
  return f;
}

// The lockstep schedule behind a lock, waited on as progress arrives.
class LockstepPacer : public Pacer {
 public:
  LockstepPacer(const Args& args, std::vector<OdometryBatch> batches)
      : schedule_(Options(args, std::move(batches))), stall_timeout_ns_(FromSeconds(args.stall_timeout_s)) {}

  void OnProgress(const std::string& node, const NodeProgress& p) {
    std::lock_guard<std::mutex> lock(mutex_);
    schedule_.OnProgress(node, p);
    changed_.notify_all();
  }
  void Start(int64_t) override {}
  bool Skips(const ReplayMessage& m) override {
    const MessageFacts facts = Facts(m);
    std::lock_guard<std::mutex> lock(mutex_);
    return !schedule_.Admit(m.topic, facts);
  }
  bool WaitFor(const ReplayMessage&) override { return Wait([this] { return schedule_.MayPublish(); }); }
  void Published(const ReplayMessage&) override {
    std::lock_guard<std::mutex> lock(mutex_);
    schedule_.Published();
  }
  bool Finish() override { return Wait([this] { return schedule_.Done(); }); }
  // Why the replay stopped waiting ("" for a shutdown).
  const std::string& failure() const { return failure_; }

 private:
  static LockstepReplayOptions Options(const Args& args, std::vector<OdometryBatch> batches) {
    LockstepReplayOptions o;
    o.nodes = args.lockstep_nodes;
    o.ready_nodes = args.lockstep_wait;
    o.odometry_node = args.lockstep_odometry;
    o.batches = std::move(batches);
    // As the live trigger source: fusion and the camera nodes apply calibrations to tiles.
    for (const std::string& n : o.nodes) {
      if (n == "fusion_node" || n.rfind("camera_node/", 0) == 0) o.calibration_users.push_back(n);
    }
    return o;
  }
  template <class Condition>
  bool Wait(const Condition& condition) {
    std::unique_lock<std::mutex> lock(mutex_);
    const TimeNs deadline = MonotonicNow() + stall_timeout_ns_;
    while (!condition()) {
      if (ShutdownRequested()) return false;
      if (MonotonicNow() >= deadline) {
        failure_ = "lockstep: " + std::to_string(ToSeconds(stall_timeout_ns_)) + " s waiting for " + schedule_.Waiting();
        return false;
      }
      changed_.wait_for(lock, std::chrono::milliseconds(100));
    }
    return true;
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  LockstepReplay schedule_;
  const TimeNs stall_timeout_ns_;
  std::string failure_;
};

// The odometry source's progress through the whole recording, in order (LockstepReplayOptions).
std::vector<OdometryBatch> OdometryBatches(const std::vector<RecordingFile>& files, const std::string& node) {
  std::vector<OdometryBatch> batches;
  if (node.empty()) return batches;
  for (const RecordingFile& f : files) {
    mcap::MessageQuery query;
    for (const auto& [id, channel] : f.summary.channels) {
      if (channel.topic == topics::Progress::kName) query.channels.insert(id);
    }
    if (query.channels.empty()) continue;
    mcap::ReadMessages(*f.source, f.summary, query, [&](const mcap::Message& m) {
      const std::string topic = topics::Progress::kName;
      asparagus_msgs::msg::Progress p;
      if (!Decode(ReplayMessage{topic, 0, m}, p)) {
        throw BadFile(topic + ": the message of log time " + std::to_string(m.log_time_ns) + " cannot be read as its type");
      }
      if (p.node() == node) batches.push_back({FromMsgTime(p.header().stamp()), p.outputs()});
      return true;
    });
  }
  return batches;
}

int Run(const Args& args) {
  std::vector<std::unique_ptr<FileSource>> sources;
  const std::vector<RecordingFile> files = OpenFiles(args, sources);
  ReplayOptions options;
  options.loop = args.loop;
  options.start_offset_ns = FromSeconds(args.start_offset_s);
  options.topics = args.topics;
  std::map<WriterKey, ChannelInfo> topics;
  try {
    topics = ReplayWriters(files, args.topics);
  } catch (const std::invalid_argument& e) {
    throw BadFile(e.what());
  }
  dds::LoadProfiles(args.profiles);
  dds::Participant participant(args.domain, "replay");
  std::map<WriterKey, std::unique_ptr<dds::RawWriter>> writers;
  for (const auto& [key, info] : topics) {
    writers[key] = std::make_unique<dds::RawWriter>(participant, key.first, info.dds_type, info.qos);
  }
  // Lockstep: the processes' progress, read by a participant of its own (the first has a raw
  // writer of the same type name when the progress topic is replayed).
  std::unique_ptr<LockstepPacer> lockstep;
  std::unique_ptr<dds::Participant> listening;
  std::unique_ptr<dds::Reader<topics::Progress>> progress;
  if (args.lockstep) {
    try {
      lockstep = std::make_unique<LockstepPacer>(args, OdometryBatches(files, args.lockstep_odometry));
    } catch (const mcap::FormatError& e) {
      throw BadFile(std::string("reading the odometry source's progress: ") + e.what());
    } catch (const std::invalid_argument& e) {
      throw BadFile(e.what());
    }
    listening = std::make_unique<dds::Participant>(args.domain, "replay_progress");
    progress = std::make_unique<dds::Reader<topics::Progress>>(
        *listening, [&](const auto& msg, const auto&) { lockstep->OnProgress(msg.node(), dds::FromMsg(msg)); });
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
  TimedPacer timed(clock, args.rate);
  Pacer& pacer = lockstep ? static_cast<Pacer&>(*lockstep) : timed;
  uint64_t refused = 0;
  ReplayResult result;
  try {
    result = Replay(files, options, pacer, [&](const ReplayMessage& m) {
      if (!writers.at({m.topic, m.writer})->Write(m.message.data, m.message.size)) ++refused;
    });
  } catch (const mcap::FormatError& e) {
    throw BadFile(std::string("during the replay: ") + e.what());
  }
  // Reliable readers get what is in flight before the writers go.
  std::vector<dds::RawWriter*> ending;
  for (const auto& [key, w] : writers) ending.push_back(w.get());
  if (!dds::AwaitAcknowledgmentsOfEach(kAcknowledgmentWaitNs, ending)) {
    std::fprintf(stderr, "replay: a reader had not acknowledged every message within %.0f s of the end\n",
                 ToSeconds(kAcknowledgmentWaitNs));
  }
  std::set<std::string> topic_names;
  for (const auto& [key, w] : writers) topic_names.insert(key.first);
  std::printf("replay: %llu messages on %zu topics (%zu writers), %llu skipped, %d pass(es)%s; %llu refused by the middleware\n",
              static_cast<unsigned long long>(result.published), topic_names.size(), writers.size(),
              static_cast<unsigned long long>(result.skipped), result.passes, result.stopped ? ", stopped" : "",
              static_cast<unsigned long long>(refused));
  if (lockstep && !lockstep->failure().empty()) {
    std::fprintf(stderr, "replay: %s\n", lockstep->failure().c_str());
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::recording

int main(int argc, char** argv) {
  using namespace asparagus::recording;
  const asparagus::CommandSpec spec{{"--profiles", "--domain", "--rate", "--start-offset", "--topics", "--wait-for-readers",
                                     "--pace", "--lockstep-nodes", "--lockstep-wait", "--lockstep-odometry",
                                     "--stall-timeout-s"},
                                    {"--loop", "--recover"},
                                    true};
  return asparagus::RunCommand("replay", argc, argv, spec, kUsage, ParseArgs, [](const Args& args) {
        try {
          return Run(args);
        } catch (const BadFile& e) {
          std::fprintf(stderr, "replay: %s\n", e.what());
          return 2;
        }
      });
}
