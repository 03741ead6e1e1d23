#include "monitoring/node/ws_server.h"

#define ASIO_STANDALONE
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <map>
#include <mutex>
#include <stdexcept>

#include "common/log.h"
#include "monitoring/send_queue.h"

namespace asparagus::monitoring {
namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;
constexpr const char* kComponent = "asparagus_bridge";
// What may wait in websocketpp's own buffer of a connection; the rest waits in its SendQueue.
constexpr size_t kSocketBacklogBytes = 1'000'000;
constexpr auto kRetryPeriod = std::chrono::milliseconds(5);

}  // namespace

struct WsServer::Impl {
  struct Client {
    explicit Client(size_t limit) : queue(limit) {}
    Subscriptions subscriptions;
    SendQueue queue;
  };

  WsServerOptions options;
  std::vector<Channel> channels;
  HttpHandler http_handler;
  Server server;
  std::thread thread;
  mutable std::mutex mutex;
  std::map<Handle, Client, std::owner_less<Handle>> clients;
  std::atomic<bool> pump_posted{false};
  std::unique_ptr<asio::steady_timer> retry_timer;
  bool retry_armed = false;
  uint64_t sent = 0, bytes_sent = 0, dropped_by_closed = 0;

  bool Validate(Handle h) {
    Server::connection_ptr con = server.get_con_from_hdl(h);
    for (const std::string& p : con->get_requested_subprotocols()) {
      if (p == kFoxgloveSubprotocol) {
        con->select_subprotocol(p);
        return true;
      }
    }
    con->set_status(websocketpp::http::status_code::bad_request);
    con->set_body(std::string("this server speaks the ") + kFoxgloveSubprotocol + " subprotocol only\n");
    return false;
  }

  void Open(Handle h) {
    std::lock_guard<std::mutex> lock(mutex);
    Client& c = clients.emplace(h, Client(options.client_queue_bytes)).first->second;
    c.queue.Push({std::make_shared<const std::string>(ServerInfoJson(options.server_name, std::to_string(WallClockNow()))),
                  false, false});
    c.queue.Push({std::make_shared<const std::string>(AdvertiseJson(channels)), false, false});
    SchedulePump();
  }

  void Close(Handle h) {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = clients.find(h);
    if (it == clients.end()) return;
    dropped_by_closed += it->second.queue.dropped_messages();
    clients.erase(it);
  }

  void Message(Handle h, Server::message_ptr message) {
    if (message->get_opcode() != websocketpp::frame::opcode::text) return;  // no client publishing
    std::lock_guard<std::mutex> lock(mutex);
    auto it = clients.find(h);
    if (it == clients.end()) return;
    Client& c = it->second;
    std::vector<std::string> errors;
    try {
      const ClientRequest r = ParseClientRequest(message->get_payload());
      for (const auto& [subscription, channel] : r.subscriptions) {
        const bool known = channel >= 1 && channel <= channels.size();
        if (auto e = c.subscriptions.Subscribe(subscription, channel, known)) errors.push_back(*e);
      }
      for (uint32_t subscription : r.unsubscriptions) {
        if (auto e = c.subscriptions.Unsubscribe(subscription)) errors.push_back(*e);
      }
      if (!r.ignored_op.empty()) errors.push_back("op \"" + r.ignored_op + "\" is not offered by this server");
    } catch (const std::invalid_argument& e) {
      errors.push_back(std::string("request ignored: ") + e.what());
    }
    for (const std::string& e : errors) {
      c.queue.Push({std::make_shared<const std::string>(StatusJson(StatusLevel::kError, e)), false, true});
    }
    SchedulePump();
  }

  void Http(Handle h) {
    Server::connection_ptr con = server.get_con_from_hdl(h);
    std::optional<HttpResponse> r;
    try {
      r = http_handler(con->get_resource());
    } catch (const std::exception& e) {
      r = HttpResponse{500, "text/plain", std::string("error: ") + e.what() + "\n"};
    }
    if (!r) r = HttpResponse{404, "text/plain", "not found: " + con->get_resource() + "\n"};
    con->set_status(static_cast<websocketpp::http::status_code::value>(r->status));
    if (!r->content_type.empty()) con->append_header("Content-Type", r->content_type);
    con->append_header("Cache-Control", "no-store");
    con->set_body(std::move(r->body));
  }

  // Called with `mutex` held, from any thread.
  void SchedulePump() {
    if (!pump_posted.exchange(true)) asio::post(server.get_io_service(), [this] { Pump(); });
  }

  // On the server's thread: takes from each client's queue what fits below kSocketBacklogBytes in
  // its connection's buffer (under the lock, which DDS threads take to queue), then sends it
  // (without the lock); retries soon for clients still behind.
  void Pump() {
    pump_posted = false;
    std::vector<std::pair<Server::connection_ptr, std::vector<OutgoingMessage>>> batches;
    bool behind = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (auto& [h, c] : clients) {
        websocketpp::lib::error_code ec;
        Server::connection_ptr con = server.get_con_from_hdl(h, ec);
        if (ec || con->get_state() != websocketpp::session::state::open) continue;
        std::vector<OutgoingMessage> batch;
        size_t bytes = con->get_buffered_amount();
        while (c.queue.size() > 0 && bytes < kSocketBacklogBytes) {
          batch.push_back(*c.queue.Pop());
          bytes += batch.back().payload->size();
        }
        behind = behind || c.queue.size() > 0;
        if (!batch.empty()) batches.emplace_back(con, std::move(batch));
      }
    }
    uint64_t messages = 0, bytes = 0;
    for (auto& [con, batch] : batches) {
      for (const OutgoingMessage& m : batch) {
        const auto op = m.binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text;
        if (con->send(*m.payload, op)) break;  // an error: the close handler follows
        ++messages;
        bytes += m.payload->size();
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    sent += messages;
    bytes_sent += bytes;
    if (behind && !retry_armed) {
      retry_armed = true;
      retry_timer->expires_after(kRetryPeriod);
      retry_timer->async_wait([this](const asio::error_code& ec) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          retry_armed = false;
        }
        if (!ec) Pump();
      });
    }
  }
};

WsServer::WsServer(WsServerOptions options, std::vector<Channel> channels, HttpHandler http_handler)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->channels = std::move(channels);
  impl_->http_handler = std::move(http_handler);
  Server& s = impl_->server;
  s.clear_access_channels(websocketpp::log::alevel::all);
  s.clear_error_channels(websocketpp::log::elevel::all);
  s.init_asio();
  s.set_reuse_addr(true);
  Impl* impl = impl_.get();
  s.set_validate_handler([impl](Handle h) { return impl->Validate(h); });
  s.set_open_handler([impl](Handle h) { impl->Open(h); });
  s.set_close_handler([impl](Handle h) { impl->Close(h); });
  s.set_fail_handler([impl](Handle h) { impl->Close(h); });
  s.set_message_handler([impl](Handle h, Server::message_ptr m) { impl->Message(h, m); });
  s.set_http_handler([impl](Handle h) { impl->Http(h); });
  impl_->retry_timer = std::make_unique<asio::steady_timer>(s.get_io_service());
}

WsServer::~WsServer() { Stop(); }

void WsServer::Start() {
  Server& s = impl_->server;
  asio::error_code ec;
  const asio::ip::address address = asio::ip::make_address(impl_->options.address, ec);
  if (ec) throw std::runtime_error("--address " + impl_->options.address + ": " + ec.message());
  websocketpp::lib::error_code wec;
  s.listen(asio::ip::tcp::endpoint(address, impl_->options.port), wec);
  if (wec) {
    throw std::runtime_error("cannot listen on " + impl_->options.address + ":" + std::to_string(impl_->options.port) +
                             ": " + wec.message());
  }
  const auto local = s.get_local_endpoint(ec);
  port_ = ec ? impl_->options.port : local.port();
  s.start_accept();
  impl_->thread = std::thread([this] {
    try {
      impl_->server.run();
    } catch (const std::exception& e) {
      LogError(kComponent, "the server's thread stopped: ", e.what());
    }
  });
}

void WsServer::Stop() {
  if (!impl_->thread.joinable()) return;
  Server& s = impl_->server;
  asio::post(s.get_io_service(), [this] {
    Server& srv = impl_->server;
    websocketpp::lib::error_code ec;
    srv.stop_listening(ec);
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (auto& [h, c] : impl_->clients) srv.close(h, websocketpp::close::status::going_away, "server stops", ec);
    impl_->retry_timer->cancel();
  });
  // Connections that do not finish their closing handshake within a second are dropped.
  const TimeNs deadline = MonotonicNow() + kNsPerSecond;
  while (MonotonicNow() < deadline) {
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      if (impl_->clients.empty()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  s.stop();
  impl_->thread.join();
}

// The frames (a copy of the sample each) are made outside the lock; the lock only covers finding
// the subscribers and appending to their queues.
void WsServer::Publish(uint32_t channel_id, TimeNs receive_time_ns, const uint8_t* data, size_t size) {
  std::vector<std::pair<Handle, uint32_t>> subscribers;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (auto& [h, c] : impl_->clients) {
      if (const auto subscription = c.subscriptions.SubscriptionOf(channel_id)) subscribers.emplace_back(h, *subscription);
    }
  }
  if (subscribers.empty()) return;
  std::vector<std::shared_ptr<const std::string>> frames;
  for (const auto& [h, subscription] : subscribers) {
    frames.push_back(std::make_shared<const std::string>(MessageDataFrame(subscription, receive_time_ns, data, size)));
  }
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (size_t i = 0; i < subscribers.size(); ++i) {
    auto it = impl_->clients.find(subscribers[i].first);
    // Still there, and still subscribed under the same id.
    if (it == impl_->clients.end() || it->second.subscriptions.SubscriptionOf(channel_id) != subscribers[i].second) continue;
    it->second.queue.Push({frames[i], true, true});
  }
  impl_->SchedulePump();
}

void WsServer::Broadcast(StatusLevel level, const std::string& message) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->clients.empty()) return;
  const auto text = std::make_shared<const std::string>(StatusJson(level, message));
  for (auto& [h, c] : impl_->clients) c.queue.Push({text, false, true});
  impl_->SchedulePump();
}

std::set<uint32_t> WsServer::SubscribedChannels() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::set<uint32_t> channels;
  for (const auto& [h, c] : impl_->clients) {
    for (uint32_t id : c.subscriptions.Channels()) channels.insert(id);
  }
  return channels;
}

WsServerStats WsServer::Stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  WsServerStats s;
  s.clients = static_cast<int>(impl_->clients.size());
  s.messages_sent = impl_->sent;
  s.messages_dropped = impl_->dropped_by_closed;
  s.bytes_sent = impl_->bytes_sent;
  for (const auto& [h, c] : impl_->clients) s.messages_dropped += c.queue.dropped_messages();
  return s;
}

}  // namespace asparagus::monitoring
