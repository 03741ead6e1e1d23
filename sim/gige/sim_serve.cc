// sim_serve <dataset> [--rate-hz R] [--loop] [--first-address A] [--max-frames N]
// Serves a dataset's cameras as GigE Vision cameras (one address and serial per camera) until
// Ctrl-C. See sim/gige/README.md.
#include <arpa/inet.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "common/log.h"
#include "sim/gige/camera_server.h"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Usage(const char* why) {
  std::fprintf(stderr,
               "sim_serve: %s\n"
               "usage: sim_serve <dataset> [--rate-hz R] [--loop] [--first-address 127.0.0.2]\n"
               "                 [--max-frames N]\n"
               "  Serves camera i of <dataset>/rig.pbtxt on first-address + i with serial = its\n"
               "  id; the rate defaults to the rig's trigger_rate_hz.\n",
               why);
  return 2;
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

int main(int argc, char** argv) {
  using namespace asparagus;
  using namespace asparagus::sim::gige;
  std::string dataset, first_address = "127.0.0.2";
  double rate_hz = 0;
  bool loop = false;
  long long max_frames = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    if (arg == "--loop") {
      loop = true;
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
    } else if (!arg.empty() && arg[0] == '-') {
      return Usage(("unknown option " + arg).c_str());
    } else if (dataset.empty()) {
      dataset = arg;
    } else {
      return Usage("more than one dataset given");
    }
  }
  if (dataset.empty()) return Usage("no dataset given");

  try {
    LogInfo("sim_serve", "loading ", dataset);
    LoadedDataset loaded = LoadDataset(dataset, max_frames);
    ServerOptions options;
    options.rate_hz = rate_hz > 0 ? rate_hz : loaded.rig.trigger_rate_hz();
    options.loop = loop;
    std::vector<CameraSpec> specs;
    for (int c = 0; c < loaded.rig.camera_size(); ++c) {
      const config::Camera& cam = loaded.rig.camera(c);
      specs.push_back({cam.id(), AddressPlus(first_address, c), cam.width_px(), cam.height_px(),
                       cam.pixel_format()});
    }
    CameraServer server(specs, loaded.frames, options);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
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
    auto next_report = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!g_stop && !server.Finished()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (std::chrono::steady_clock::now() >= next_report) {
        next_report += std::chrono::seconds(10);
        for (int c = 0; c < server.camera_count(); ++c) {
          const ServedCameraStats st = server.Stats(c);
          LogInfo("sim_serve", server.spec(c).serial, ": sent ", st.frames_sent, ", dropped ",
                  st.frames_dropped, ", format mismatches ", st.format_mismatches,
                  ", trigger ", st.last_trigger);
        }
      }
    }
    std::printf("%s\n", g_stop ? "stopped" : "dataset finished");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_serve: %s\n", e.what());
    return 1;
  }
  return 0;
}
