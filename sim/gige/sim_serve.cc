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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/text_format.h>

#include "common/log.h"
#include "common/node_main.h"
#include "common/rig.h"
#include "sim/gige/camera_server.h"
#include "sim/gige/lockstep_trigger.h"
#include "sim/trigger_schedule.h"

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
    "  With --print-rig, --pace lockstep sets each camera's stall_timeout_s to an hour.\n";

int Usage(const std::string& why) {
  std::fprintf(stderr, "sim_serve: %s\n%s", why.c_str(), kUsage);
  return 2;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

std::string AddressPlus(const std::string& first, int i) {
  in_addr a{};
  if (inet_pton(AF_INET, first.c_str(), &a) != 1) return "";
  a.s_addr = htonl(ntohl(a.s_addr) + static_cast<uint32_t>(i));
  char out[INET_ADDRSTRLEN];
  inet_ntop(AF_INET, &a, out, sizeof out);
  return out;
}

}  // namespace

static int Serve(int argc, char** argv) {
  using namespace asparagus;
  using namespace asparagus::sim::gige;
  std::string dataset, first_address = "127.0.0.2";
  double rate_hz = 0;
  bool loop = false;
  bool start_together = false;
  bool print_rig = false;
  long long max_frames = 0;
  std::string stamps_file, ready_file;
  bool lockstep = false;
  bool have_domain = false;
  LockstepTriggerOptions lockstep_options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (arg == "--loop") {
      loop = true;
    } else if (arg == "--start-together") {
      start_together = true;
    } else if (arg == "--print-rig") {
      print_rig = true;
    } else if (arg == "--rate-hz") {
      const char* v = value("--rate-hz");
      if (v == nullptr) return Usage("--rate-hz needs a value");
      rate_hz = std::atof(v);
      if (!(rate_hz > 0 && rate_hz <= 1000)) return Usage("--rate-hz must be in (0, 1000]");
    } else if (arg == "--first-address") {
      const char* v = value("--first-address");
      if (v == nullptr || AddressPlus(v, 0).empty()) return Usage("--first-address needs an IPv4 address");
      first_address = v;
    } else if (arg == "--max-frames") {
      const char* v = value("--max-frames");
      if (v == nullptr || std::atoll(v) <= 0) return Usage("--max-frames needs a positive count");
      max_frames = std::atoll(v);
    } else if (arg == "--ready-file") {
      const char* v = value("--ready-file");
      if (v == nullptr) return Usage("--ready-file needs a file");
      ready_file = v;
    } else if (arg == "--wall-clock-stamps") {
      const char* v = value("--wall-clock-stamps");
      if (v == nullptr) return Usage("--wall-clock-stamps needs a file");
      stamps_file = v;
    } else if (arg == "--pace") {
      const char* v = value("--pace");
      if (v == nullptr || (std::string(v) != "realtime" && std::string(v) != "lockstep")) {
        return Usage("--pace needs realtime or lockstep");
      }
      lockstep = std::string(v) == "lockstep";
    } else if (arg == "--domain") {
      const char* v = value("--domain");
      if (v == nullptr || std::atoll(v) < 0 || std::atoll(v) > 232) return Usage("--domain needs a DDS domain id 0..232");
      lockstep_options.domain_id = static_cast<uint32_t>(std::atoll(v));
      have_domain = true;
    } else if (arg == "--profiles") {
      const char* v = value("--profiles");
      if (v == nullptr || SplitList(v).empty()) return Usage("--profiles needs Fast DDS XML files, comma-separated");
      lockstep_options.profiles = SplitList(v);
    } else if (arg == "--lockstep-calib") {
      lockstep_options.calib_node = true;
    } else if (arg == "--lockstep-odometry") {
      const char* v = value("--lockstep-odometry");
      if (v == nullptr || *v == '\0') return Usage("--lockstep-odometry needs a process name");
      lockstep_options.odometry_node = v;
    } else if (arg == "--lockstep-wait") {
      const char* v = value("--lockstep-wait");
      if (v == nullptr) return Usage("--lockstep-wait needs process names, comma-separated");
      lockstep_options.ready_nodes = SplitList(v);
    } else if (arg == "--stall-timeout-s") {
      const char* v = value("--stall-timeout-s");
      if (v == nullptr || !(std::atof(v) > 0)) return Usage("--stall-timeout-s needs a positive time");
      lockstep_options.stall_timeout_s = std::atof(v);
    } else if (!arg.empty() && arg[0] == '-') {
      return Usage("unknown option " + arg);
    } else if (dataset.empty()) {
      dataset = arg;
    } else {
      return Usage("more than one dataset given");
    }
  }
  if (dataset.empty()) return Usage("no dataset given");
  if (lockstep && !print_rig && (!have_domain || lockstep_options.profiles.empty())) {
    return Usage("--pace lockstep needs --domain and --profiles");
  }
  if (lockstep && loop) return Usage("--loop and --pace lockstep exclude each other (lockstep has no laps)");

  try {
    if (print_rig) {
      config::Rig rig = LoadRig(dataset + "/rig.pbtxt");
      for (int c = 0; c < rig.camera_size(); ++c) {
        config::Camera* cam = rig.mutable_camera(c);
        cam->mutable_aravis()->set_serial(cam->id());
        cam->mutable_aravis()->set_address(AddressPlus(first_address, c));
        // A lockstep trigger can wait as long as the slowest process takes.
        if (lockstep) cam->mutable_aravis()->set_stall_timeout_s(3600);
      }
      std::string text;
      google::protobuf::TextFormat::PrintToString(rig, &text);
      std::printf("# The rig of %s, its cameras served by sim_serve.\n%s", dataset.c_str(), text.c_str());
      return 0;
    }
    LogInfo("sim_serve", "loading ", dataset);
    LoadedDataset loaded = LoadDataset(dataset, max_frames);
    if (ShutdownRequested()) return 0;
    ServerOptions options;
    options.rate_hz = rate_hz > 0 ? rate_hz : loaded.rig.trigger_rate_hz();
    options.loop = loop;
    options.start_together = start_together;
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

int main(int argc, char** argv) {
  return asparagus::RunMain("sim_serve", [&] { return Serve(argc, argv); });
}
