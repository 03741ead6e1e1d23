// sim_serve <dataset> [options]: serves a dataset's cameras as GigE Vision cameras (one address
// and serial per camera) until Ctrl-C, in realtime or lockstep pacing. sim_serve --print-rig
// <dataset>: prints the dataset's rig with each camera's source set to the GigE Vision camera
// sim_serve serves for it, for the nodes' configuration. See sim/gige/README.md; --help.
#include <arpa/inet.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/text_format.h>

#include "common/command_line.h"
#include "common/log.h"
#include "common/node_main.h"
#include "common/rig.h"
#include "sim/gige/camera_server.h"
#include "sim/gige/lockstep_trigger.h"
#include "sim/trigger_schedule.h"

namespace asparagus::sim::gige {
namespace {

constexpr const char* kUsage =
    "usage: sim_serve <dataset> [--rate-hz R] [--loop] [--first-address 127.0.0.2]\n"
    "                 [--max-frames N] [--wall-clock-stamps FILE] [--ready-file FILE]\n"
    "                 [--start-together] [--pace realtime|lockstep] [lockstep options]\n"
    "       sim_serve --print-rig <dataset> [--first-address A] [--pace realtime|lockstep]\n"
    "  Serves camera i of <dataset>/rig.pbtxt on first-address + i with serial = its\n"
    "  id; the rate defaults to the rig's trigger_rate_hz. With --wall-clock-stamps,\n"
    "  frames carry the wall-clock time of their trigger, and FILE receives, once the\n"
    "  first frame is sent, the lines first_trigger_stamp_ns, period_ns, triggers,\n"
    "  frame_indices (the dataset frame of trigger k is frame_indices[k % triggers]),\n"
    "  pacing, and in lockstep the stamps of the triggers.\n"
    "  With --start-together, trigger 0 waits until every camera streams (at most 10 s);\n"
    "  until then the cameras send black frames stamped 0.\n"
    "  --pace lockstep: trigger k+1 fires only once every process has finished trigger k\n"
    "  (rt/asparagus/progress; deploy/README.md, \"Pacing\"); frames carry the dataset's stamps;\n"
    "  no laps. Lockstep options:\n"
    "    --domain N --profiles A.xml,B.xml   the DDS domain and Fast DDS XML files (required)\n"
    "    --lockstep-calib                    calib_node takes features and publishes calibrations\n"
    "    --lockstep-odometry NAME            NAME publishes odometry up to each trigger\n"
    "    --lockstep-wait A,B                 further processes to wait for before trigger 0\n"
    "    --stall-timeout-s S                 a trigger waiting longer fires anyway (default 60)\n"
    "  With --print-rig, --pace lockstep sets each camera's stall_timeout_s to an hour, frame_retention_s to 60.\n";

std::string AddressPlus(const std::string& first, int i) {
  in_addr a{};
  if (inet_pton(AF_INET, first.c_str(), &a) != 1) return "";
  a.s_addr = htonl(ntohl(a.s_addr) + static_cast<uint32_t>(i));
  char out[INET_ADDRSTRLEN];
  inet_ntop(AF_INET, &a, out, sizeof out);
  return out;
}


struct ServeArgs {
  std::string dataset, first_address = "127.0.0.2";
  double rate_hz = 0;  // 0: the rig's trigger rate
  bool loop = false, start_together = false, print_rig = false, lockstep = false;
  long long max_frames = 0;
  std::string stamps_file, ready_file;
  LockstepTriggerOptions lockstep_options;
};

const CommandSpec kSpec{{"--rate-hz", "--first-address", "--max-frames", "--ready-file", "--wall-clock-stamps", "--pace",
                         "--domain", "--profiles", "--lockstep-odometry", "--lockstep-wait", "--stall-timeout-s"},
                        {"--loop", "--start-together", "--print-rig", "--lockstep-calib"},
                        true};

ServeArgs ParseArgs(const CommandLine& c) {
  ServeArgs a;
  if (c.positional().size() != 1) throw UsageError(c.positional().empty() ? "no dataset given" : "more than one dataset given");
  a.dataset = c.positional()[0];
  a.loop = c.Has("--loop"), a.start_together = c.Has("--start-together"), a.print_rig = c.Has("--print-rig");
  a.rate_hz = c.Number("--rate-hz", 0);
  if (c.Has("--rate-hz") && !(a.rate_hz > 0 && a.rate_hz <= 1000)) throw UsageError("--rate-hz must be in (0, 1000]");
  a.first_address = c.Text("--first-address", a.first_address);
  if (AddressPlus(a.first_address, 0).empty()) throw UsageError("--first-address needs an IPv4 address");
  a.max_frames = c.Integer("--max-frames", 0, 1);
  a.ready_file = c.Text("--ready-file"), a.stamps_file = c.Text("--wall-clock-stamps");
  const std::string pace = c.Text("--pace", "realtime");
  if (pace != "realtime" && pace != "lockstep") throw UsageError("--pace needs realtime or lockstep, got '" + pace + "'");
  a.lockstep = pace == "lockstep";
  LockstepTriggerOptions& o = a.lockstep_options;
  o.domain_id = static_cast<uint32_t>(c.Integer("--domain", 0, 0));
  if (o.domain_id > 232) throw UsageError("--domain needs a DDS domain id 0..232");
  o.profiles = SplitList(c.Text("--profiles"));
  if (c.Has("--profiles") && o.profiles.empty()) throw UsageError("--profiles needs Fast DDS XML files, comma-separated");
  o.calib_node = c.Has("--lockstep-calib");
  o.odometry_node = c.Text("--lockstep-odometry", o.odometry_node);
  if (c.Has("--lockstep-odometry") && o.odometry_node.empty()) throw UsageError("--lockstep-odometry needs a process name");
  if (c.Has("--lockstep-wait")) o.ready_nodes = SplitList(c.Text("--lockstep-wait"));
  o.stall_timeout_s = c.Number("--stall-timeout-s", o.stall_timeout_s);
  if (!(o.stall_timeout_s > 0)) throw UsageError("--stall-timeout-s needs a positive time");
  if (a.lockstep && !a.print_rig && (!c.Has("--domain") || o.profiles.empty())) {
    throw UsageError("--pace lockstep needs --domain and --profiles");
  }
  if (a.lockstep && a.loop) throw UsageError("--loop and --pace lockstep exclude each other (lockstep has no laps)");
  return a;
}

int Serve(const ServeArgs& args) {
  const std::string &dataset = args.dataset, &first_address = args.first_address;
  const std::string &stamps_file = args.stamps_file, &ready_file = args.ready_file;
  const bool loop = args.loop, lockstep = args.lockstep;
  LockstepTriggerOptions lockstep_options = args.lockstep_options;
  try {
    if (args.print_rig) {
      config::Rig rig = LoadRig(dataset + "/rig.pbtxt");
      for (int c = 0; c < rig.camera_size(); ++c) {
        config::Camera* cam = rig.mutable_camera(c);
        cam->mutable_aravis()->set_serial(cam->id());
        cam->mutable_aravis()->set_address(AddressPlus(first_address, c));
        // A lockstep trigger can wait as long as the slowest process takes. These cameras are
        // threads of a busy process, paused at times in the middle of a frame, and cannot resend
        // a packet: in lockstep, where no other frame is on its way, a frame gets a minute to
        // arrive whole. (Aravis delivers frames in order, so in realtime a long retention would
        // hold every later frame behind one that lost a packet.)
        if (lockstep) {
          cam->mutable_aravis()->set_stall_timeout_s(3600);
          cam->mutable_aravis()->set_frame_retention_s(60);
        }
      }
      std::string text;
      google::protobuf::TextFormat::PrintToString(rig, &text);
      std::printf("# The rig of %s, its cameras served by sim_serve.\n%s", dataset.c_str(), text.c_str());
      return 0;
    }
    LogInfo("sim_serve", "loading ", dataset);
    LoadedDataset loaded = LoadDataset(dataset, args.max_frames);
    if (ShutdownRequested()) return 0;
    ServerOptions options;
    options.rate_hz = args.rate_hz > 0 ? args.rate_hz : loaded.rig.trigger_rate_hz();
    options.loop = loop;
    options.start_together = args.start_together;
    options.wall_clock_stamps = !stamps_file.empty() && !lockstep;
    options.lockstep = lockstep;
    std::vector<CameraSpec> specs;
    for (int c = 0; c < loaded.rig.camera_size(); ++c) {
      const config::Camera& cam = loaded.rig.camera(c);
      specs.push_back({cam.id(), AddressPlus(first_address, c), cam.width_px(), cam.height_px(),
                       cam.pixel_format()});
    }
    CameraServer server(specs, loaded.frames, options);
    std::printf("serving %d camera(s), %lld trigger(s) at %.3f Hz%s\n", server.camera_count(),
                static_cast<long long>(loaded.frames->TriggerCount()), options.rate_hz,
                loop ? ", looping" : "");
    for (int c = 0; c < server.camera_count(); ++c) {
      const CameraSpec& s = server.spec(c);
      std::printf("  %s  serial %s  device id Aravis-Fake-%s  %ux%u %s\n", s.address.c_str(),
                  s.serial.c_str(), s.serial.c_str(), s.width_px, s.height_px,
                  config::PixelFormat_Name(s.pixel_format).c_str());
    }
    std::fflush(stdout);
    // Every camera is listening: clients may open them now.
    if (!ready_file.empty()) std::fclose(std::fopen(ready_file.c_str(), "w"));
    if (lockstep) {
      for (int c = 0; c < server.camera_count(); ++c) lockstep_options.camera_ids.push_back(server.spec(c).serial);
      const LockstepTriggerReport report = DriveLockstep(server, *loaded.frames, lockstep_options, [&] {
        if (stamps_file.empty()) return;
        sim::TriggerSchedule schedule;
        schedule.lockstep = true;
        schedule.frame_indices = loaded.frame_indices;
        for (int64_t k = 0; k < loaded.frames->TriggerCount(); ++k) schedule.stamps.push_back(loaded.frames->TriggerStamp(k));
        schedule.first_stamp_ns = schedule.stamps.front();
        schedule.period_ns = server.TriggerPeriod();
        sim::WriteTriggerSchedule(stamps_file, schedule);
      });
      std::printf("lockstep: fired %lld trigger(s), %lld stall(s)\n", static_cast<long long>(report.triggers),
                  static_cast<long long>(report.stalls));
      return 0;
    }
    auto next_report = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    bool stamps_written = stamps_file.empty();
    while (!ShutdownRequested() && !server.Finished()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(stamps_written ? 100 : 5));
      if (!stamps_written && server.FirstTriggerStamp()) {
        sim::TriggerSchedule schedule;
        schedule.first_stamp_ns = *server.FirstTriggerStamp();
        schedule.period_ns = server.TriggerPeriod();
        schedule.frame_indices = loaded.frame_indices;
        sim::WriteTriggerSchedule(stamps_file, schedule);
        stamps_written = true;
      }
      if (std::chrono::steady_clock::now() >= next_report) {
        next_report += std::chrono::seconds(10);
        for (int c = 0; c < server.camera_count(); ++c) {
          const ServedCameraStats st = server.Stats(c);
          LogInfo("sim_serve", server.spec(c).serial, ": sent ", st.frames_sent, ", dropped ",
                  st.frames_dropped, ", format mismatches ", st.format_mismatches, ", black ",
                  st.black_frames, ", untriggered ", st.untriggered_frames, ", late ",
                  st.triggers_sent_late, ", skipped ", st.triggers_skipped, ", trigger ",
                  st.last_trigger);
        }
      }
    }
    std::printf("%s\n", ShutdownRequested() ? "stopped" : "dataset finished");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_serve: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace asparagus::sim::gige

int main(int argc, char** argv) {
  using namespace asparagus::sim::gige;
  return asparagus::RunCommand("sim_serve", argc, argv, kSpec, kUsage, ParseArgs, Serve);
}
