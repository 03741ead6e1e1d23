#include "common/gige_stream.h"

#include <arv.h>
#include <dirent.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>

namespace asparagus {
namespace {

// Sets SO_RCVBUF of this process's UDP socket bound to `port`.
void SetReceiveBuffer(guint16 port, int bytes) {
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return;
  while (const dirent* entry = readdir(dir)) {
    const int fd = std::atoi(entry->d_name);
    if (fd <= 2 || fd == dirfd(dir)) continue;
    sockaddr_in address{};
    socklen_t length = sizeof address;
    int type = 0;
    socklen_t type_length = sizeof type;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0 &&
        address.sin_family == AF_INET && ntohs(address.sin_port) == port &&
        getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &type_length) == 0 && type == SOCK_DGRAM) {
      setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
    }
  }
  closedir(dir);
}

}  // namespace

ArvStream* OpenGigeStream(ArvCamera* camera, unsigned buffer_count, GError** error,
                          size_t* payload_bytes, double frame_retention_s) {
  if (arv_camera_is_gv_device(camera)) {
    arv_camera_gv_set_stream_options(camera, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  }
  GError* local = nullptr;
  const gint payload = arv_camera_get_payload(camera, &local);
  if (local == nullptr && (payload <= 0 || buffer_count == 0)) {
    // A stream without buffers, or of empty ones, would open and never deliver a frame.
    local = g_error_new(ARV_DEVICE_ERROR, ARV_DEVICE_ERROR_UNKNOWN,
                        "cannot stream %u buffers of a %d-byte payload", buffer_count, payload);
  }
  ArvStream* stream = nullptr;
  if (local == nullptr) stream = arv_camera_create_stream(camera, nullptr, nullptr, &local);
  if (stream == nullptr) {
    if (local == nullptr) {
      local = g_error_new_literal(ARV_DEVICE_ERROR, ARV_DEVICE_ERROR_UNKNOWN, "no stream");
    }
    g_propagate_error(error, local);
    return nullptr;
  }
  if (ARV_IS_GV_STREAM(stream)) {
    // A frame comes as a burst of packets. Aravis applies its own socket-buffer setting at the
    // first frame's leader, late for the first frame's burst: apply it to the socket now too.
    const int rcvbuf =
        static_cast<int>(std::min<int64_t>(int64_t{payload} * buffer_count, G_MAXINT / 2));
    g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
                 rcvbuf, nullptr);
    SetReceiveBuffer(arv_gv_stream_get_port(ARV_GV_STREAM(stream)), rcvbuf);
    if (frame_retention_s > 0) {
      const double us = std::min(frame_retention_s * 1e6, static_cast<double>(G_MAXUINT));
      g_object_set(stream, "frame-retention", static_cast<guint>(us), nullptr);
    }
  }
  for (unsigned i = 0; i < buffer_count; ++i) {
    arv_stream_push_buffer(stream, arv_buffer_new(static_cast<size_t>(payload), nullptr));
  }
  if (payload_bytes != nullptr) *payload_bytes = static_cast<size_t>(payload);
  return stream;
}

}  // namespace asparagus
