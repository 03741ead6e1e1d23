// The bridge's server on one port: the Foxglove WebSocket protocol (foxglove.websocket.v1) for
// viewers, and plain HTTP for the page (its files, and what `http_handler` answers). Each WebSocket
// client has its own SendQueue: Publish() only appends to the queues of the subscribed clients and
// returns (a DDS reader's thread never waits for a socket); the server's one thread writes each
// client's queue to its socket as fast as that client reads, and a client that reads too slowly
// loses its oldest data, not the others'.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/time.h"
#include "monitoring/foxglove_protocol.h"

namespace asparagus::monitoring {

struct HttpResponse {
  int status = 200;
  std::string content_type;
  std::string body;
};

struct WsServerOptions {
  std::string address = "0.0.0.0";
  uint16_t port = 8765;  // 0: any free port (port() tells which)
  size_t client_queue_bytes = 16'000'000;
  std::string server_name = "asparagus_bridge";
};

struct WsServerStats {
  int clients = 0;
  uint64_t messages_sent = 0;
  uint64_t bytes_sent = 0;
  uint64_t messages_dropped = 0;  // over every client's send limit
};

class WsServer {
 public:
  using HttpHandler = std::function<std::optional<HttpResponse>(const std::string& resource)>;

  WsServer(WsServerOptions options, std::vector<Channel> channels, HttpHandler http_handler);
  ~WsServer();
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  // Binds and starts serving; throws std::runtime_error naming the address when it cannot bind.
  void Start();
  void Stop();
  uint16_t port() const { return port_; }

  // Any thread: the sample goes to each client subscribed to `channel_id`.
  void Publish(uint32_t channel_id, TimeNs receive_time_ns, const uint8_t* data, size_t size);
  // Any thread: a status message to every client.
  void Broadcast(StatusLevel level, const std::string& message);
  // The channels some client subscribes to.
  std::set<uint32_t> SubscribedChannels() const;
  WsServerStats Stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  uint16_t port_ = 0;
};

}  // namespace asparagus::monitoring
