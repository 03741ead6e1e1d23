#include "tests/monitoring/monitoring_support.h"

#define ASIO_STANDALONE
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "common/contract_msgs.h"
#include "common/msg_conversions.h"

namespace asparagus::testing {

FakeNode::FakeNode(uint32_t domain, const std::string& name)
    : name_(name), participant_(domain, name), diagnostics_(participant_, name, "test"), progress_(participant_, name) {}

void FakeNode::Report(dds::Health level, const std::string& message, const dds::DiagnosticValues& values) {
  diagnostics_.Publish(WallClockNow(), level, message, values);
}

void FakeNode::Progress(TimeNs stamp) {
  NodeProgress p;
  p.stamp_ns = stamp;
  p.inputs = ++instants_;
  p.outputs = instants_;
  progress_.Publish(p);
}

ScenePublisher::ScenePublisher(uint32_t domain)
    : participant_(domain, "scene"), image_(participant_), hypotheses_(participant_), tracks_(participant_),
      targets_(participant_) {}

int ScenePublisher::MatchedReaders() const { return image_.MatchedReaders(); }

void ScenePublisher::PublishInstant(int k, int tracks) {
  const TimeNs stamp = WallClockNow();
  sensor_msgs::msg::Image image;
  image.header().stamp(ToMsgTime(stamp));
  image.header().frame_id("rig");
  image.width(1000);
  image.height(800);
  image.step(1000);
  image.encoding("mono8");
  std::vector<uint8_t> data(1000 * 800);
  for (int v = 0; v < 800; ++v) {
    for (int u = 0; u < 1000; ++u) data[v * 1000 + u] = static_cast<uint8_t>((u + v + k) % 256);
  }
  image.data(std::move(data));
  image_.Write(image);
  HypothesisArray h;
  h.trigger_stamp_ns = stamp;
  h.hypotheses.resize(1);
  h.hypotheses[0].base_rig = {0.1, 0.05};
  h.ground_image_published = true;
  hypotheses_.Write(ToMsg(h));
  TrackArray t;
  t.trigger_stamp_ns = stamp;
  for (int i = 0; i < tracks; ++i) {
    Track track;
    track.id = 100 + i;
    track.state = k >= 5 ? TrackState::kDecided : TrackState::kConfirmed;
    track.decision = k >= 5 ? Decision::kHarvest : Decision::kNone;
    track.base_rig = {0.2 - 0.01 * k, -0.1 + 0.1 * i};
    track.base_field = track.base_rig;
    track.base_covariance_m2 = Eigen::Matrix2d::Identity() * 4e-6;
    track.stem_length_m = 0.22;
    track.associated_frames = k + 1;
    t.tracks.push_back(track);
  }
  tracks_.Write(ToMsg(t));
  if (k == 5) {
    HarvestTarget target;
    target.trigger_stamp_ns = stamp;
    target.track_id = 100;
    target.decision = Decision::kHarvest;
    target.stem_length_m = 0.22;
    target.cut_point_field = {0.15, -0.1, 0.02};
    targets_.Write(ToMsg(target));
  }
}

Repeat::Repeat(std::chrono::milliseconds period, std::function<void(int)> body)
    : thread_([this, period, body = std::move(body)] {
        for (int k = 0; !stop_.load(); ++k) {
          body(k);
          std::this_thread::sleep_for(period);  // the publishing rate, not a synchronisation
        }
      }) {}

void Repeat::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

Bridge::Bridge(uint32_t domain, const std::string& log, const std::vector<std::string>& extra)
    : process_([&] {
        std::vector<std::string> argv = {ASPARAGUS_BINARY_DIR "/bin/asparagus_bridge", "--profiles", kProfiles, "--domain",
                                         std::to_string(domain), "--port", "0", "--address", "127.0.0.1", "--rig", kRig};
        argv.insert(argv.end(), extra.begin(), extra.end());
        return argv;
      }(),
               log) {
  const std::regex line(R"(ws://127\.0\.0\.1:(\d+))");
  WaitUntil(
      [&] {
        std::smatch m;
        const std::string text = FileText(log);
        if (!std::regex_search(text, m, line)) return false;
        port_ = static_cast<uint16_t>(std::stoi(m[1]));
        return true;
      },
      std::chrono::seconds(10));
}

namespace {
int Connect(uint16_t port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

void SendAll(int fd, const std::string& data) {
  size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<size_t>(n);
  }
}
}  // namespace

std::pair<int, std::string> HttpGet(uint16_t port, const std::string& path) {
  const int fd = Connect(port);
  if (fd < 0) return {0, ""};
  SendAll(fd, "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n");
  std::string response;
  char buffer[65536];
  for (ssize_t n; (n = recv(fd, buffer, sizeof buffer, 0)) > 0;) response.append(buffer, static_cast<size_t>(n));
  close(fd);
  const size_t body = response.find("\r\n\r\n");
  if (response.size() < 12 || body == std::string::npos) return {0, response};
  return {std::stoi(response.substr(9, 3)), response.substr(body + 4)};
}

struct FoxgloveClient::Impl {
  using Client = websocketpp::client<websocketpp::config::asio_client>;
  Client client;
  websocketpp::connection_hdl handle;
  std::thread thread;
  std::mutex mutex;
  std::vector<std::string> texts, binaries;
  std::map<uint32_t, size_t> counts;
  bool keep_binaries = true;
};

FoxgloveClient::FoxgloveClient(uint16_t port, bool keep_binaries) : impl_(std::make_unique<Impl>()) {
  impl_->keep_binaries = keep_binaries;
  auto& c = impl_->client;
  c.clear_access_channels(websocketpp::log::alevel::all);
  c.clear_error_channels(websocketpp::log::elevel::all);
  c.init_asio();
  c.set_open_handler([this](websocketpp::connection_hdl) { open_ = true; });
  c.set_close_handler([this](websocketpp::connection_hdl) { open_ = false; });
  c.set_message_handler([this](websocketpp::connection_hdl, Impl::Client::message_ptr m) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (m->get_opcode() == websocketpp::frame::opcode::text) {
      impl_->texts.push_back(m->get_payload());
    } else {
      const std::string& f = m->get_payload();
      if (f.size() >= 5) {
        uint32_t id = 0;
        for (int i = 3; i >= 0; --i) id = (id << 8) | static_cast<uint8_t>(f[1 + i]);
        ++impl_->counts[id];
      }
      if (impl_->keep_binaries) impl_->binaries.push_back(f);
      ++binary_count_;
    }
  });
  websocketpp::lib::error_code ec;
  auto con = c.get_connection("ws://127.0.0.1:" + std::to_string(port) + "/", ec);
  if (ec) throw std::runtime_error("websocket client: " + ec.message());
  con->add_subprotocol("foxglove.websocket.v1");
  impl_->handle = con->get_handle();
  c.connect(con);
  impl_->thread = std::thread([this] { impl_->client.run(); });
}

FoxgloveClient::~FoxgloveClient() {
  websocketpp::lib::error_code ec;
  impl_->client.close(impl_->handle, websocketpp::close::status::normal, "done", ec);
  impl_->client.stop();
  impl_->thread.join();
}

void FoxgloveClient::SendText(const std::string& text) {
  websocketpp::lib::error_code ec;
  impl_->client.send(impl_->handle, text, websocketpp::frame::opcode::text, ec);
}

std::vector<std::string> FoxgloveClient::Texts() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->texts;
}

std::map<uint32_t, size_t> FoxgloveClient::CountsBySubscription() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->counts;
}

std::vector<std::string> FoxgloveClient::Binaries() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->binaries;
}

StalledClient::StalledClient(uint16_t port, const std::string& subscribe_json) {
  fd_ = socket(AF_INET, SOCK_STREAM, 0);
  const int small = 4096;
  setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);  // before connect: the window stays small
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("stalled client: connect");
  SendAll(fd_,
          "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
          "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
  // One masked text frame (RFC 6455 5.2), mask 0: the payload as is.
  std::string frame = "\x81";
  const size_t n = subscribe_json.size();
  if (n < 126) {
    frame += static_cast<char>(0x80 | n);
  } else {
    frame += static_cast<char>(0x80 | 126);
    frame += static_cast<char>(n >> 8);
    frame += static_cast<char>(n & 0xff);
  }
  frame += std::string(4, '\0') + subscribe_json;
  SendAll(fd_, frame);
}

StalledClient::~StalledClient() { close(fd_); }

double ResidentMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return -1;
}

}  // namespace asparagus::testing
