#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "camera_node/capture/aravis_capture.h"
#include "camera_node/capture/dataset_replay.h"
#include "sim/gige/camera_server.h"
#include "sim/gige/test/gige_test_util.h"
#include "tests/support/test_support.h"

namespace asparagus::camera {
namespace {

using sim::gige::CameraServer;
using sim::gige::testing::Fnv1a;
using sim::gige::testing::RandomFrames;

constexpr TimeNs kPeriod = 20'000'000;  // 50 Hz
constexpr TimeNs kFirstStamp = 1'000'000'000;
constexpr TimeNs kWait = 50'000'000;

config::Camera AravisCamera(const std::string& serial, const std::string& address, int w, int h,
                            config::PixelFormat format) {
  config::Camera c;
  c.set_id("cam0");
  c.set_width_px(w);
  c.set_height_px(h);
  c.set_pixel_format(format);
  if (!serial.empty()) c.mutable_aravis()->set_serial(serial);
  if (!address.empty()) c.mutable_aravis()->set_address(address);
  c.mutable_aravis()->set_frame_rate_hz(50);
  c.mutable_aravis()->set_exposure_s(0.005);
  c.mutable_aravis()->set_packet_size_bytes(8000);
  c.mutable_aravis()->set_buffer_count(6);
  return c;
}

AravisCaptureOptions FastFaults() {
  AravisCaptureOptions o;
  o.stall_timeout_ns = 300'000'000;
  o.reconnect_initial_ns = 50'000'000;
  o.reconnect_max_ns = 200'000'000;
  return o;
}

// Pulls frames until `n` arrived or the deadline passed.
std::vector<Frame> Take(FrameSource& source, size_t n, double deadline_s) {
  std::vector<Frame> out;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(deadline_s);
  while (out.size() < n && std::chrono::steady_clock::now() < end) {
    if (auto f = source.Next(kWait)) out.push_back(std::move(*f));
  }
  return out;
}

// Pulls (and discards) frames until `done(status)` or the deadline passed.
template <class Pred>
bool WaitStatus(FrameSource& source, Pred done, double deadline_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(deadline_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done(source.Status())) return true;
    source.Next(kWait);
  }
  return done(source.Status());
}

int64_t TriggerOf(TimeNs stamp, int n) { return ((stamp - kFirstStamp) / kPeriod) % n; }

TEST(AravisCapture, FramesFromAServedCameraHaveItsFormatSizeContentAndStamps) {
  auto frames = RandomFrames(1, 8, 640, 480, CV_8UC3, kPeriod, kFirstStamp);
  CameraServer server({{"CAPRGB", "127.0.0.2", 640, 480, config::RGB8}}, frames, {50.0, true});
  AravisCapture capture(AravisCamera("", "127.0.0.2", 640, 480, config::RGB8), FastFaults());
  const std::vector<Frame> got = Take(capture, 10, 10.0);
  ASSERT_EQ(got.size(), 10u) << capture.Status().last_error;
  for (const Frame& f : got) {
    EXPECT_EQ(f.camera_id, "cam0");
    EXPECT_EQ(f.pixel_format, config::RGB8);
    ASSERT_EQ(f.raw.type(), CV_8UC3);
    ASSERT_EQ(f.raw.size(), cv::Size(640, 480));
    ASSERT_EQ((f.trigger_stamp_ns - kFirstStamp) % kPeriod, 0);
    EXPECT_EQ(Fnv1a(f.raw), Fnv1a(*frames->Frame(0, TriggerOf(f.trigger_stamp_ns, 8))));
  }
  const CaptureStatus s = capture.Status();
  EXPECT_EQ(s.state, CaptureState::kStreaming);
  EXPECT_GE(s.frames, 10u);
  EXPECT_EQ(s.incomplete_buffers, 0u);
  EXPECT_EQ(s.reconnects, 0u);
}

// The rig's cameras triggered together from the first instant however late each client starts
// (sim_serve --start-together): alone, a camera streams untriggered frames, stamped 0, which are
// dropped but keep it from being taken for stalled; once both stream, each one's first frame is
// trigger 0.
TEST(AravisCapture, UntriggeredFramesAreDroppedAndBothCamerasStartAtTriggerZero) {
  auto frames = RandomFrames(2, 20, 160, 120, CV_8UC1, kPeriod, kFirstStamp);
  sim::gige::ServerOptions options{50.0, true};
  options.start_together = true;
  CameraServer server({{"TOGA", "127.0.0.2", 160, 120, config::MONO8},
                       {"TOGB", "127.0.0.3", 160, 120, config::MONO8}},
                      frames, options);
  // a is not read while b opens its camera: a queue of 4 holds a's trigger 0 meanwhile.
  AravisCaptureOptions queued = FastFaults();
  queued.queue_capacity = 4;
  AravisCapture a(AravisCamera("", "127.0.0.2", 160, 120, config::MONO8), queued);
  // 20 periods: longer than the stall timeout (300 ms).
  ASSERT_TRUE(WaitStatus(a, [](const CaptureStatus& s) { return s.unstamped_frames >= 20; }, 10.0))
      << a.Status().last_error;
  EXPECT_EQ(a.Status().frames, 0u);
  EXPECT_EQ(a.Status().reconnects, 0u);
  EXPECT_EQ(a.Status().faults, 0u);

  AravisCapture b(AravisCamera("", "127.0.0.3", 160, 120, config::MONO8), FastFaults());
  const std::vector<Frame> first_a = Take(a, 1, 10.0);
  const std::vector<Frame> first_b = Take(b, 1, 10.0);
  ASSERT_EQ(first_a.size(), 1u) << a.Status().last_error;
  ASSERT_EQ(first_b.size(), 1u) << b.Status().last_error;
  EXPECT_EQ(first_a[0].trigger_stamp_ns, kFirstStamp);
  EXPECT_EQ(first_b[0].trigger_stamp_ns, kFirstStamp);
  EXPECT_EQ(Fnv1a(first_a[0].raw), Fnv1a(*frames->Frame(0, 0)));
  EXPECT_EQ(Fnv1a(first_b[0].raw), Fnv1a(*frames->Frame(1, 0)));
  EXPECT_EQ(a.Status().reconnects, 0u);
}

// A node that falls behind skips to the newest frame (frame_queue_frames 1, the rig's default):
// after a pause of several periods the frame it takes is the last one delivered, not the oldest
// of a backlog, and the frames it skipped are counted as overruns.
TEST(AravisCapture, AConsumerThatLagsGetsTheNewestFrame) {
  auto frames = RandomFrames(1, 8, 160, 120, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"LAG", "127.0.0.2", 160, 120, config::MONO8}}, frames, {50.0, true});
  AravisCaptureOptions options = FastFaults();
  options.queue_capacity = 1;
  AravisCapture capture(AravisCamera("", "127.0.0.2", 160, 120, config::MONO8), options);
  const std::vector<Frame> first = Take(capture, 1, 10.0);
  ASSERT_EQ(first.size(), 1u) << capture.Status().last_error;
  const uint64_t delivered_first = capture.Status().frames;
  // Not taking frames until 5 more have been discarded.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (capture.Status().overruns < 5 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const CaptureStatus lagged = capture.Status();
  ASSERT_GE(lagged.overruns, 5u);
  const std::vector<Frame> next = Take(capture, 1, 10.0);
  ASSERT_EQ(next.size(), 1u);
  // At least the newest frame delivered when it was taken (a later one may have come meanwhile).
  const int64_t skipped = (next[0].trigger_stamp_ns - first[0].trigger_stamp_ns) / kPeriod;
  EXPECT_GE(skipped, static_cast<int64_t>(lagged.frames - delivered_first)) << lagged.overruns << " overruns";
}

TEST(AravisCapture, SelectsTheCameraBySerialAndTakesARegion) {
  auto frames = RandomFrames(2, 4, 320, 240, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"OTHER", "127.0.0.3", 320, 240, config::BAYER_RG8},
                       {"WANTED", "127.0.0.4", 320, 240, config::BAYER_RG8}},
                      frames, {50.0, true});
  config::Camera cfg = AravisCamera("WANTED", "", 160, 120, config::BAYER_RG8);
  cfg.mutable_aravis()->set_offset_x_px(32);
  cfg.mutable_aravis()->set_offset_y_px(16);
  AravisCapture capture(cfg, FastFaults());
  const std::vector<Frame> got = Take(capture, 3, 10.0);
  ASSERT_EQ(got.size(), 3u) << capture.Status().last_error;
  for (const Frame& f : got) {
    ASSERT_EQ(f.raw.size(), cv::Size(160, 120));
    const cv::Mat served = (*frames->Frame(1, TriggerOf(f.trigger_stamp_ns, 4)))(cv::Rect(32, 16, 160, 120));
    EXPECT_EQ(Fnv1a(f.raw), Fnv1a(served));
  }
}

TEST(AravisCapture, StoppedCameraIsReportedAndReconnectedWhenItComesBack) {
  auto frames = RandomFrames(1, 4, 160, 120, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"FLAKY", "127.0.0.5", 160, 120, config::MONO8}}, frames, {50.0, true});
  AravisCapture capture(AravisCamera("", "127.0.0.5", 160, 120, config::MONO8), FastFaults());
  ASSERT_EQ(Take(capture, 5, 10.0).size(), 5u) << capture.Status().last_error;

  server.StopCamera(0);
  ASSERT_TRUE(WaitStatus(capture, [](const CaptureStatus& s) {
    return s.state == CaptureState::kReconnecting;
  }, 10.0));
  const CaptureStatus down = capture.Status();
  EXPECT_GE(down.faults, 1u);
  EXPECT_NE(down.last_error.find("127.0.0.5"), std::string::npos) << down.last_error;
  EXPECT_EQ(down.reconnects, 0u);

  server.StartCamera(0);
  ASSERT_TRUE(WaitStatus(capture, [](const CaptureStatus& s) {
    return s.reconnects == 1 && s.state == CaptureState::kStreaming;
  }, 15.0)) << capture.Status().last_error;
  const uint64_t before = capture.Status().frames;
  const std::vector<Frame> again = Take(capture, 5, 10.0);
  ASSERT_EQ(again.size(), 5u);
  EXPECT_GE(capture.Status().frames, before + 5);
  EXPECT_EQ(Fnv1a(again.back().raw), Fnv1a(*frames->Frame(0, TriggerOf(again.back().trigger_stamp_ns, 4))));
}

// A client killed mid-stream (a camera node's kill -9) leaves the acquisition running: its successor
// takes the camera once the heartbeat times out and gets the frames. Without stopping the dead
// client's acquisition first, Aravis' fake camera went on sending to the dead stream whenever the
// heartbeat timeout and the take-over came in one packet.
TEST(AravisCapture, TheSuccessorOfAClientKilledMidStreamGetsTheFrames) {
  auto frames = RandomFrames(1, 4, 160, 120, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"KILLED", "127.0.0.7", 160, 120, config::MONO8}}, frames, {50.0, true});
  asparagus::testing::TempDir dir;
  const std::string log = dir.path() + "/client.log";
  {
    asparagus::testing::ChildProcess client({STREAM_CLIENT, "127.0.0.7"}, log);
    ASSERT_TRUE(asparagus::testing::WaitUntil(
        [&] {
          std::ifstream in(log);
          for (std::string line; std::getline(in, line);) {
            if (line == "streaming") return true;
          }
          return false;
        },
        std::chrono::seconds(20), std::chrono::milliseconds(20)))
        << "the client never streamed";
    ASSERT_EQ(::kill(client.pid(), SIGKILL), 0);
    int status = 0;
    ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return !client.Running(&status); }, std::chrono::seconds(5),
                                              std::chrono::milliseconds(10)));
    ASSERT_TRUE(WIFSIGNALED(status));
  }
  // A restarted node's start-up, not a synchronisation: its take-over write then retries across the
  // camera's heartbeat timeout (3 s after the dead client's last heartbeat), as a camera_node
  // restarted by the supervisor did.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const uint64_t sent_before = server.Stats(0).frames_sent;
  // As in lockstep (sim_serve --print-rig): no stall recovery, whose reopening would hide the fault.
  AravisCaptureOptions lockstep = FastFaults();
  lockstep.stall_timeout_ns = 3600 * kNsPerSecond;
  AravisCapture capture(AravisCamera("", "127.0.0.7", 160, 120, config::MONO8), lockstep);
  const std::vector<Frame> got = Take(capture, 5, 20.0);
  ASSERT_EQ(got.size(), 5u) << capture.Status().last_error;
  EXPECT_GT(server.Stats(0).frames_sent, sent_before);
  for (const Frame& f : got) {
    EXPECT_EQ(Fnv1a(f.raw), Fnv1a(*frames->Frame(0, TriggerOf(f.trigger_stamp_ns, 4))));
  }
}

TEST(AravisCapture, SettingTheCameraRefusesIsFatalAndNamed) {
  auto frames = RandomFrames(1, 2, 160, 120, CV_8UC1, kPeriod);
  CameraServer server({{"GAIN", "127.0.0.6", 160, 120, config::MONO8}}, frames, {50.0, true});
  config::Camera cfg = AravisCamera("", "127.0.0.6", 160, 120, config::MONO8);
  cfg.mutable_aravis()->set_gain_db(40);  // the simulated camera's gain goes to 10
  AravisCapture capture(cfg, FastFaults());
  ASSERT_TRUE(WaitStatus(capture, [](const CaptureStatus& s) {
    return s.state == CaptureState::kFailed;
  }, 10.0));
  EXPECT_NE(capture.Status().last_error.find("gain 40"), std::string::npos)
      << capture.Status().last_error;
}

TEST(AravisCapture, AbsentCameraKeepsTryingWithoutFrames) {
  AravisCapture capture(AravisCamera("", "127.0.0.7", 160, 120, config::MONO8), FastFaults());
  ASSERT_TRUE(WaitStatus(capture, [](const CaptureStatus& s) { return s.faults >= 2; }, 15.0));
  EXPECT_EQ(capture.Status().state, CaptureState::kConnecting);
  EXPECT_EQ(capture.Status().frames, 0u);
  EXPECT_THROW(AravisCapture(config::Camera()), std::invalid_argument);
}

class ReplayDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("capture_dataset_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "cam0");
    std::ofstream csv(dir_ / "frames.csv");
    csv << "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz\n";
    for (int i = 0; i < 5; ++i) {
      csv << 10 + i << "," << kFirstStamp + i * kPeriod << ",0,0,0,1,0,0,0\n";
      if (i == 2) continue;  // dropped
      char name[16];
      std::snprintf(name, sizeof name, "%06d.png", 10 + i);
      cv::imwrite((dir_ / "cam0" / name).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, i)));
    }
    camera_.set_id("cam0");
    camera_.set_width_px(64);
    camera_.set_height_px(48);
    camera_.set_pixel_format(config::RGB8);
    camera_.mutable_dataset()->set_path(dir_.filename().string());
    camera_.mutable_dataset()->set_realtime(false);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  config::Camera camera_;
};

TEST_F(ReplayDataset, GivesTheFramesAndStampsOfFramesCsv) {
  auto source = OpenFrameSource(camera_, dir_.parent_path().string());
  std::vector<Frame> got;
  while (auto f = source->Next(kWait)) got.push_back(std::move(*f));
  ASSERT_EQ(got.size(), 4u);
  const int64_t rows[] = {0, 1, 3, 4};
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame_index, static_cast<uint64_t>(10 + rows[i]));
    EXPECT_EQ(got[i].trigger_stamp_ns, kFirstStamp + rows[i] * kPeriod);
    EXPECT_EQ(got[i].pixel_format, config::RGB8);
    EXPECT_EQ(got[i].raw.at<cv::Vec3b>(0, 0), cv::Vec3b(rows[i], 2, 1)) << "R, G, B";
  }
  EXPECT_EQ(source->Status().state, CaptureState::kFinished);
  EXPECT_EQ(source->Status().dropped_frames, 1u);
  EXPECT_EQ(source->Status().frames, 4u);
}

TEST_F(ReplayDataset, RealtimeKeepsTheRecordedSpacing) {
  DatasetReplay replay(camera_, dir_.string(), true);
  const auto start = std::chrono::steady_clock::now();
  std::vector<Frame> got;
  while (replay.Status().state == CaptureState::kStreaming) {
    if (auto f = replay.Next(kWait)) got.push_back(std::move(*f));
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(got.size(), 4u);
  EXPECT_GE(elapsed, ToSeconds(4 * kPeriod) * 0.98);  // last frame 4 periods after the first
}

TEST_F(ReplayDataset, WrongSizeIsFatalAndNamesTheFile) {
  cv::imwrite((dir_ / "cam0" / "000011.png").string(), cv::Mat(10, 10, CV_8UC3));
  DatasetReplay replay(camera_, dir_.string(), false);
  ASSERT_TRUE(replay.Next(kWait).has_value());
  EXPECT_FALSE(replay.Next(kWait).has_value());
  EXPECT_EQ(replay.Status().state, CaptureState::kFailed);
  EXPECT_NE(replay.Status().last_error.find("cam0/000011.png: is 10x10"), std::string::npos)
      << replay.Status().last_error;
  EXPECT_THROW(DatasetReplay(camera_, (dir_ / "nope").string(), false), std::runtime_error);
}

}  // namespace
}  // namespace asparagus::camera
