// A camera client for capture_test to kill: streams the camera at ADDRESS (the test's namespace)
// through AravisCapture and prints "streaming" once its first frame arrived, until it is killed.
#include <cstdio>
#include <string>

#include "camera_node/capture/aravis_capture.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: stream_client ADDRESS\n");
    return 2;
  }
  asparagus::config::Camera camera;
  camera.set_id("cam0");
  camera.set_width_px(160);
  camera.set_height_px(120);
  camera.set_pixel_format(asparagus::config::MONO8);
  camera.mutable_aravis()->set_address(argv[1]);
  camera.mutable_aravis()->set_packet_size_bytes(8000);
  asparagus::camera::AravisCapture capture(camera, {});
  bool said = false;
  while (true) {
    if (capture.Next(50'000'000) && !said) {
      std::printf("streaming\n");
      std::fflush(stdout);
      said = true;
    }
  }
}
