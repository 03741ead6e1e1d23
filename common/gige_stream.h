// The one way this project opens an Aravis stream (camera_node's capture, the simulator's tests
// and tools): for a GigE Vision camera, on the stream's own UDP socket with a receive buffer
// sized for its buffer pool. No DDS, no project types; links Aravis only.
#pragma once

#include <cstddef>

typedef struct _ArvCamera ArvCamera;
typedef struct _ArvStream ArvStream;
typedef struct _GError GError;

namespace asparagus {

// Creates the stream of `camera` (opened, settings applied: the payload is read here) and pushes
// `buffer_count` buffers of the payload size; acquisition is not started. For a GigE Vision
// camera the stream receives on an ordinary UDP socket bound to its own port, not on a packet
// socket (which Aravis 0.8 uses given CAP_NET_RAW, and which takes every IP packet of the host
// until its filter is attached: another camera's frame became the new stream's first), and the
// socket's receive buffer holds the whole pool (capped by net.core.rmem_max) from the start, not
// only from the first frame's leader. Null with *error set (when `error` is not null) on failure,
// also for no buffers or an empty payload.
// `payload_bytes`, when not null, receives the payload size. `frame_retention_s` > 0 sets how long
// an incomplete frame waits for its missing packets (0: Aravis's default).
ArvStream* OpenGigeStream(ArvCamera* camera, unsigned buffer_count, GError** error,
                          std::size_t* payload_bytes = nullptr, double frame_retention_s = 0);

}  // namespace asparagus
