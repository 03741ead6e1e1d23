// sim_gige_rate [--cameras N] [--width W] [--height H] [--format BAYER_RG8|RGB8|MONO8]
//               [--rate-hz R] [--seconds S] [--packet-size B] [--host-network]
// Measures what this machine sustains: serves N simulated GigE Vision cameras (random frames,
// looped) and captures from all of them with Aravis clients in the same process, then prints
// frames per second and incomplete buffers per camera. By default it runs in a private network
// namespace (127.0.0.2 ..), so it neither needs nor changes the host's addresses.
#include <sys/resource.h>

#include <opencv2/core.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "common/command_line.h"
#include "common/gige_stream.h"
#include "sim/gige/camera_server.h"

using namespace asparagus;
using namespace asparagus::sim::gige;

namespace {

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Client {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  uint64_t complete = 0, incomplete = 0;
};

struct Args {
  int cameras = 3, width = 2048, height = 1536, packet_size = 8192;
  double rate_hz = 55, seconds = 5;
  bool host_network = false;
  config::PixelFormat format = config::BAYER_RG8;
};

constexpr const char* kUsage =
    "usage: sim_gige_rate [--cameras N] [--width W] [--height H] [--format BAYER_RG8|RGB8|MONO8]\n"
    "                     [--rate-hz R] [--seconds S] [--packet-size B] [--host-network]\n"
    "  Serves N simulated GigE Vision cameras and captures from all of them in this process, then prints\n"
    "  frames per second and incomplete buffers per camera (in a private network namespace by default).\n";

const CommandSpec kSpec{{"--cameras", "--width", "--height", "--format", "--rate-hz", "--seconds", "--packet-size"},
                        {"--host-network"}};

Args ParseArgs(const CommandLine& c) {
  Args a;
  a.cameras = static_cast<int>(c.Integer("--cameras", a.cameras, 1));
  a.width = static_cast<int>(c.Integer("--width", a.width, 16));
  a.height = static_cast<int>(c.Integer("--height", a.height, 16));
  a.packet_size = static_cast<int>(c.Integer("--packet-size", a.packet_size, 220));
  a.rate_hz = c.Number("--rate-hz", a.rate_hz, 1e-3);
  a.seconds = c.Number("--seconds", a.seconds, 1e-3);
  a.host_network = c.Has("--host-network");
  if (c.Has("--format") && !config::PixelFormat_Parse(c.Text("--format"), &a.format)) {
    throw UsageError("--format: unknown format '" + c.Text("--format") + "'");
  }
  return a;
}

int Run(const Args& args) {
  const int cameras = args.cameras, width = args.width, height = args.height, packet_size = args.packet_size;
  const double rate_hz = args.rate_hz, seconds = args.seconds;
  const config::PixelFormat format = args.format;
  const bool host_network = args.host_network;
  if (!host_network) {
    std::string error;
    if (!EnterPrivateLoopback(cameras + 1, &error)) {
      std::fprintf(stderr, "sim_gige_rate: %s (or pass --host-network)\n", error.c_str());
      return 1;
    }
  }
  const int kFrames = 8;
  std::vector<TimeNs> stamps;
  for (int t = 0; t < kFrames; ++t) stamps.push_back(t * FromSeconds(1.0 / rate_hz));
  auto frames = std::make_shared<InMemoryFrames>(cameras, stamps);
  cv::RNG rng(1);
  for (int c = 0; c < cameras; ++c) {
    for (int t = 0; t < kFrames; ++t) {
      cv::Mat m(height, width, format == config::RGB8 ? CV_8UC3 : CV_8UC1);
      rng.fill(m, cv::RNG::UNIFORM, 0, 256);
      frames->Set(c, t, m);
    }
  }
  std::vector<CameraSpec> specs;
  for (int c = 0; c < cameras; ++c) {
    specs.push_back({"RATE" + std::to_string(c), "127.0.0." + std::to_string(2 + c),
                     static_cast<uint32_t>(width), static_cast<uint32_t>(height), format});
  }
  try {
    CameraServer server(specs, frames, {rate_hz, true});
    std::vector<Client> clients(cameras);
    for (int c = 0; c < cameras; ++c) {
      GError* error = nullptr;
      clients[c].camera = arv_camera_new(specs[c].address.c_str(), &error);
      if (clients[c].camera == nullptr) {
        std::fprintf(stderr, "cannot open %s: %s\n", specs[c].address.c_str(), error->message);
        return 1;
      }
      arv_camera_gv_set_packet_size(clients[c].camera, packet_size, &error);
      if (error != nullptr) {
        std::fprintf(stderr, "packet size %d: %s\n", packet_size, error->message);
        return 1;
      }
      clients[c].stream = OpenGigeStream(clients[c].camera, 16, &error);
      if (clients[c].stream == nullptr) {
        std::fprintf(stderr, "stream %s: %s\n", specs[c].address.c_str(), error->message);
        return 1;
      }
    }
    for (auto& cl : clients) arv_camera_start_acquisition(cl.camera, nullptr);
    // Let the streams settle for a second before counting.
    const auto settle = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    const auto end = settle + std::chrono::duration<double>(seconds);
    double cpu0 = 0;
    bool counting = false;
    while (std::chrono::steady_clock::now() < end) {
      if (!counting && std::chrono::steady_clock::now() >= settle) {
        counting = true;
        cpu0 = CpuSeconds();
        for (auto& cl : clients) cl.complete = cl.incomplete = 0;
      }
      for (auto& cl : clients) {
        while (ArvBuffer* b = arv_stream_try_pop_buffer(cl.stream)) {
          (arv_buffer_get_status(b) == ARV_BUFFER_STATUS_SUCCESS ? cl.complete : cl.incomplete)++;
          arv_stream_push_buffer(cl.stream, b);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const double cpu = CpuSeconds() - cpu0;
    std::printf("%d camera(s) %dx%d %s at %.1f Hz, packet %d B, %.1f s:\n", cameras, width, height,
                config::PixelFormat_Name(format).c_str(), rate_hz, packet_size, seconds);
    for (int c = 0; c < cameras; ++c) {
      std::printf("  %s: %.1f fps complete, %llu incomplete\n", specs[c].address.c_str(),
                  clients[c].complete / seconds,
                  static_cast<unsigned long long>(clients[c].incomplete));
    }
    std::printf("  process CPU %.2f cores (server + clients)\n", cpu / seconds);
    for (auto& cl : clients) {
      arv_camera_stop_acquisition(cl.camera, nullptr);
      g_object_unref(cl.stream);
      g_object_unref(cl.camera);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_gige_rate: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return RunCommand("sim_gige_rate", argc, argv, kSpec, kUsage, ParseArgs, Run); }
