// asparagus_top: `top` for the system, from rt/diagnostics only: per node its state, report rate,
// rates, drops and latency percentiles, refreshed in place until `q` or Ctrl-C (exit 0). --once
// prints one screen after --wait-s seconds of listening and exits 0. monitoring/README.md.
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <mutex>

#include "common/command_line.h"
#include "common/node_main.h"
#include "common/raw_dds.h"
#include "common/topic_catalogue.h"
#include "monitoring/decode.h"
#include "monitoring/top_view.h"
#include "monitoring/topic_health.h"

namespace asparagus::monitoring {
namespace {

constexpr const char* kUsage =
    "usage: asparagus_top --profiles A.xml,B.xml [--domain N] [--once] [--wait-s 2.5] [--refresh-s 1]\n"
    "Every node's state, rates, drops and latency percentiles from rt/diagnostics, refreshed in place;\n"
    "q or Ctrl-C quits. --once prints one screen after listening --wait-s seconds, then exits.\n";

struct Args {
  std::vector<std::string> profiles;
  uint32_t domain = 0;
  bool once = false;
  double wait_s = 2.5, refresh_s = 1;
};

Args ParseArgs(const CommandLine& c) {
  Args a;
  ParseDdsOptions(c, &a.profiles, &a.domain);
  a.once = c.Has("--once");
  a.wait_s = c.Number("--wait-s", 2.5, 0);
  a.refresh_s = c.Number("--refresh-s", 1, 0.05);
  return a;
}

// stdin in non-canonical mode without echo (keys one by one, Ctrl-C still a signal), restored
// when destroyed; nothing when stdin is no terminal.
class RawTerminal {
 public:
  RawTerminal() {
    if (!isatty(STDIN_FILENO) || tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~RawTerminal() {
    if (active_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  bool active() const { return active_; }

 private:
  termios saved_{};
  bool active_ = false;
};

// Waits up to `timeout_ms` for a key; true when it was q (or stdin ended).
bool QuitPressed(bool terminal, int timeout_ms) {
  if (!terminal) return WaitForShutdown(std::chrono::milliseconds(timeout_ms)), false;
  pollfd p{STDIN_FILENO, POLLIN, 0};
  if (poll(&p, 1, timeout_ms) <= 0) return false;
  char key = 0;
  const ssize_t n = read(STDIN_FILENO, &key, 1);
  return n == 0 || key == 'q' || key == 'Q';
}

size_t TerminalWidth() {
  winsize w{};
  if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &w) == 0 && w.ws_col > 0) return w.ws_col;
  return 0;
}

std::string Title(uint32_t domain) {
  char clock[16];
  const std::time_t t = std::time(nullptr);
  std::strftime(clock, sizeof clock, "%H:%M:%S", std::localtime(&t));
  return "asparagus_top  domain " + std::to_string(domain) + "  " + clock + "  (q quits)";
}

class Watch {
 public:
  explicit Watch(dds::Participant& participant, dds::WriterDiscovery& discovery)
      : discovery_(discovery),
        reader_(participant, topics::Diagnostics::kName, dds::FindCatalogueTopic(topics::Diagnostics::kName)->dds_type,
                Qos(participant), [this](dds::RawSample&& s, const dds::RawSampleInfo& i) { OnSample(s, i); }) {}

  TopScreen Screen(uint32_t domain) {
    const TimeNs now = MonotonicNow();
    std::set<WriterGuid> present;
    int writers = 0;
    for (const dds::DiscoveredWriter& w : discovery_.Writers()) {
      present.insert(w.guid);
      writers += w.topic == topics::Diagnostics::kName;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    health_.SetWriters(topics::Diagnostics::kName, writers);
    nodes_.SetPresentWriters(now, present);
    return {Title(domain), health_.Problems(now), nodes_.View(now)};
  }

 private:
  static EndpointQos Qos(dds::Participant& participant) {
    EndpointQos q = dds::WriterProfileQos(participant, topics::Diagnostics::kProfile);
    q.depth = std::max(q.depth, 32);
    return q;
  }
  void OnSample(const dds::RawSample& s, const dds::RawSampleInfo& info) {
    std::string problem;
    const auto m = Decode<topics::Diagnostics::PubSubType>(s.bytes, &problem);
    const TimeNs now = MonotonicNow();
    std::lock_guard<std::mutex> lock(mutex_);
    if (!m) {
      health_.OnMalformed(now, topics::Diagnostics::kName, problem);
      return;
    }
    health_.OnSample(now, topics::Diagnostics::kName);
    for (const StatusReport& r : ToStatusReports(*m)) nodes_.OnStatus(now, r, info.writer_guid);
  }

  dds::WriterDiscovery& discovery_;
  std::mutex mutex_;
  NodeTable nodes_;
  TopicHealth health_{{topics::Diagnostics::kName}};
  dds::RawReader reader_;
};

void Draw(const TopScreen& screen, bool in_place) {
  std::string text = in_place ? "\x1b[H\x1b[2J" : "";
  for (const std::string& line : RenderTop(screen, in_place ? TerminalWidth() : 0)) text += line + "\n";
  std::fwrite(text.data(), 1, text.size(), stdout);
  std::fflush(stdout);
}

int Run(const Args& args) {
  dds::LoadProfiles(args.profiles);
  dds::WriterDiscovery discovery;
  dds::Participant participant(args.domain, "asparagus_top", &discovery);
  Watch watch(participant, discovery);
  if (args.once) {
    WaitForShutdown(std::chrono::nanoseconds(FromSeconds(args.wait_s)));
    Draw(watch.Screen(args.domain), false);
    return 0;
  }
  RawTerminal terminal;
  const int refresh_ms = static_cast<int>(args.refresh_s * 1000);
  while (!ShutdownRequested()) {
    Draw(watch.Screen(args.domain), isatty(STDOUT_FILENO));
    if (QuitPressed(terminal.active(), refresh_ms)) break;
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::monitoring

int main(int argc, char** argv) {
  using namespace asparagus::monitoring;
  const asparagus::CommandSpec spec{{"--profiles", "--domain", "--wait-s", "--refresh-s"}, {"--once"}};
  return asparagus::RunCommand("asparagus_top", argc, argv, spec, kUsage, ParseArgs, Run);
}
