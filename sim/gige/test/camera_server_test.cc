#include "sim/gige/camera_server.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <utility>

#include "sim/gige/test/gige_test_util.h"

namespace asparagus::sim::gige {
namespace {

using testing::Capture;
using testing::Fnv1a;
using testing::RandomFrames;
using testing::Received;

constexpr double kRate = 50.0;
constexpr TimeNs kPeriod = 20'000'000;
constexpr TimeNs kFirstStamp = 1'000'000'000;

ArvCamera* Open(const std::string& address, int packet_size = 8000) {
  GError* error = nullptr;
  ArvCamera* camera = arv_camera_new(address.c_str(), &error);
  EXPECT_EQ(error, nullptr) << (error ? error->message : "");
  if (camera != nullptr) arv_camera_gv_set_packet_size(camera, packet_size, nullptr);
  return camera;
}

// Trigger index of a received stamp of a looped provider of `n` triggers.
int64_t TriggerOf(TimeNs stamp, int n) {
  const int64_t k = (stamp - kFirstStamp) / kPeriod;  // lap length is exactly n periods here
  return k % n;
}

TEST(CameraServer, ClientCapturesFramesAtTheRateWithServedContentAndStamps) {
  const int n = 10;
  auto frames = RandomFrames(1, n, 640, 480, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"GIGE1", "127.0.0.2", 640, 480, config::BAYER_RG8}}, frames,
                      {kRate, true});
  ArvCamera* camera = Open("127.0.0.2");
  ASSERT_NE(camera, nullptr);
  EXPECT_EQ(arv_camera_get_pixel_format(camera, nullptr), ARV_PIXEL_FORMAT_BAYER_RG_8);
  EXPECT_NEAR(arv_camera_get_frame_rate(camera, nullptr), kRate, 0.01);

  const int count = 25;
  const gint64 start_us = g_get_monotonic_time();
  const std::vector<Received> got = Capture(camera, count, 10.0);
  const double elapsed_s = (g_get_monotonic_time() - start_us) * 1e-6;
  g_object_unref(camera);

  ASSERT_EQ(static_cast<int>(got.size()), count);
  int consecutive = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const Received& r = got[i];
    ASSERT_EQ(r.status, ARV_BUFFER_STATUS_SUCCESS) << "buffer " << i;
    ASSERT_EQ(r.width, 640);
    ASSERT_EQ(r.height, 480);
    ASSERT_EQ(r.data.size(), 640u * 480u);
    ASSERT_EQ((r.stamp_ns - kFirstStamp) % kPeriod, 0) << "stamp " << r.stamp_ns;
    const int64_t t = TriggerOf(r.stamp_ns, n);
    EXPECT_EQ(Fnv1a(r.data.data(), r.data.size()), Fnv1a(*frames->Frame(0, t))) << "trigger " << t;
    if (i > 0 && r.stamp_ns - got[i - 1].stamp_ns == kPeriod) ++consecutive;
    if (i > 0) {
      EXPECT_EQ(r.frame_id, got[i - 1].frame_id + 1);
    }
  }
  // One frame per trigger period: stamps advance by exactly one period, and the frames cannot
  // arrive faster than the rate.
  EXPECT_GE(consecutive, count - 3);
  EXPECT_GE(elapsed_s, (count - 1) / kRate * 0.95);
  EXPECT_EQ(server.Stats(0).frames_dropped, 0u);
}

TEST(CameraServer, Rgb8RegionIsCutFromTheServedFrame) {
  auto frames = RandomFrames(1, 4, 640, 480, CV_8UC3, kPeriod, kFirstStamp);
  CameraServer server({{"GIGE2", "127.0.0.3", 640, 480, config::RGB8}}, frames, {kRate, true});
  ArvCamera* camera = Open("127.0.0.3");
  ASSERT_NE(camera, nullptr);
  arv_camera_set_region(camera, 16, 8, 320, 240, nullptr);
  const std::vector<Received> got = Capture(camera, 3, 5.0);
  g_object_unref(camera);
  ASSERT_EQ(got.size(), 3u);
  for (const Received& r : got) {
    ASSERT_EQ(r.status, ARV_BUFFER_STATUS_SUCCESS);
    EXPECT_EQ(r.format, ARV_PIXEL_FORMAT_RGB_8_PACKED);
    ASSERT_EQ(r.width, 320);
    ASSERT_EQ(r.height, 240);
    ASSERT_EQ(r.data.size(), 320u * 240u * 3u);
    const cv::Mat expected = (*frames->Frame(0, TriggerOf(r.stamp_ns, 4)))(cv::Rect(16, 8, 320, 240));
    EXPECT_EQ(Fnv1a(r.data.data(), r.data.size()), Fnv1a(expected));
  }
}

TEST(CameraServer, DiscoveryListsEveryCameraWithItsSerialAndAddress) {
  auto frames = RandomFrames(3, 2, 64, 48, CV_8UC1, kPeriod);
  CameraServer server({{"CAM-A", "127.0.0.4", 64, 48, config::MONO8},
                       {"CAM-B", "127.0.0.5", 64, 48, config::MONO8},
                       {"CAM-C", "127.0.0.6", 64, 48, config::MONO8}},
                      frames, {kRate, true});
  arv_update_device_list();
  std::set<std::string> found;
  for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
    found.insert(std::string(arv_get_device_serial_nbr(i)) + "@" + arv_get_device_address(i));
  }
  EXPECT_TRUE(found.count("CAM-A@127.0.0.4")) << found.size();
  EXPECT_TRUE(found.count("CAM-B@127.0.0.5"));
  EXPECT_TRUE(found.count("CAM-C@127.0.0.6"));
}

TEST(CameraServer, CamerasSendTheFramesOfOneTriggerInstantTogether) {
  auto frames = RandomFrames(2, 50, 160, 120, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"SYNC0", "127.0.0.2", 160, 120, config::MONO8},
                       {"SYNC1", "127.0.0.3", 160, 120, config::MONO8}},
                      frames, {kRate, true});
  ArvCamera* a = Open("127.0.0.2");
  const std::vector<Received> first = Capture(a, 5, 5.0);
  g_object_unref(a);
  ArvCamera* b = Open("127.0.0.3");  // starts later, still on the same trigger grid
  const std::vector<Received> second = Capture(b, 5, 5.0);
  g_object_unref(b);
  ASSERT_EQ(first.size(), 5u);
  ASSERT_EQ(second.size(), 5u);
  // Not necessarily later than a's last: on a loaded machine both cameras' threads wake late,
  // and b's first can fall in the very period of a's last (seen once: 1080000000 twice).
  EXPECT_GE(second.front().stamp_ns, first.back().stamp_ns);
  for (const Received& r : second) {
    EXPECT_EQ((r.stamp_ns - kFirstStamp) % kPeriod, 0);
    EXPECT_EQ(Fnv1a(r.data.data(), r.data.size()), Fnv1a(*frames->Frame(1, TriggerOf(r.stamp_ns, 50))));
  }
}

TEST(CameraServer, DroppedFrameNeverArrivesAndTheDatasetEndStopsTheStream) {
  const int n = 12;
  auto frames = std::make_shared<InMemoryFrames>(1, [&] {
    std::vector<TimeNs> s;
    for (int t = 0; t < n; ++t) s.push_back(kFirstStamp + t * kPeriod);
    return s;
  }());
  for (int t = 0; t < n; ++t) {
    if (t != 5) frames->Set(0, t, cv::Mat(48, 64, CV_8UC1, cv::Scalar(t)));
  }
  // At 25 Hz a camera thread late by less than a period (40 ms, as on a loaded machine) skips no
  // trigger; at 100 Hz a run beside a busy process lost 2 of 11.
  CameraServer server({{"DROP", "127.0.0.7", 64, 48, config::MONO8}}, frames, {25.0, false});
  ArvCamera* camera = Open("127.0.0.7");
  ASSERT_NE(camera, nullptr);
  // Asks for more than there are; the capture ends at its deadline.
  const std::vector<Received> got = Capture(camera, n + 5, 1.5);
  g_object_unref(camera);
  std::set<int> values;
  for (const Received& r : got) {
    ASSERT_EQ(r.status, ARV_BUFFER_STATUS_SUCCESS);
    EXPECT_EQ(r.stamp_ns, kFirstStamp + r.data[0] * kPeriod) << "stamp and content agree";
    values.insert(r.data[0]);
  }
  EXPECT_EQ(values.count(5), 0u);
  EXPECT_EQ(values.size(), got.size()) << "no frame twice";
  EXPECT_EQ(got.size(), static_cast<size_t>(n - 1));
  EXPECT_EQ(server.Stats(0).frames_sent, static_cast<uint64_t>(n - 1));
  EXPECT_EQ(server.Stats(0).frames_dropped, 1u);
  EXPECT_TRUE(server.Finished());
}

// Frames of InMemoryFrames; the camera's thread, asking for trigger `late_trigger`, is held there
// for `hold_us`, as a thread that wakes late (Aravis' 100 ms poll, a busy machine).
class LateThreadFrames : public FrameProvider {
 public:
  LateThreadFrames(std::shared_ptr<InMemoryFrames> frames, int64_t late_trigger, gulong hold_us)
      : frames_(std::move(frames)), late_trigger_(late_trigger), hold_us_(hold_us) {}
  int64_t TriggerCount() const override { return frames_->TriggerCount(); }
  TimeNs TriggerStamp(int64_t t) const override { return frames_->TriggerStamp(t); }
  std::shared_ptr<const cv::Mat> Frame(int camera, int64_t trigger) override {
    if (trigger == late_trigger_) g_usleep(hold_us_);  // the scenario, not a wait for something
    return frames_->Frame(camera, trigger);
  }

 private:
  std::shared_ptr<InMemoryFrames> frames_;
  const int64_t late_trigger_;
  const gulong hold_us_;
};

// A thread late by 3.25 periods sends the triggers it overslept, late and in order, then is back
// on the grid; none is skipped (it used to send 7 after 3, so a late wake lost triggers and
// DroppedFrameNeverArrives... saw 10 of 11 frames sent).
TEST(CameraServer, LateCameraThreadSendsEveryTriggerInOrder) {
  const int n = 14;
  auto memory = RandomFrames(1, n, 64, 48, CV_8UC1, 2 * kPeriod, kFirstStamp);
  auto frames = std::make_shared<LateThreadFrames>(memory, 3, 130'000);
  CameraServer server({{"LATE", "127.0.0.7", 64, 48, config::MONO8}}, frames, {25.0, false});
  ArvCamera* camera = Open("127.0.0.7");
  ASSERT_NE(camera, nullptr);
  const std::vector<Received> got = Capture(camera, n, 5.0);  // returns once n frames arrived
  g_object_unref(camera);
  ASSERT_EQ(got.size(), static_cast<size_t>(n));
  for (int t = 0; t < n; ++t) {
    ASSERT_EQ(got[t].status, ARV_BUFFER_STATUS_SUCCESS) << t;
    EXPECT_EQ(got[t].stamp_ns, kFirstStamp + t * 2 * kPeriod) << t;
    EXPECT_EQ(Fnv1a(got[t].data.data(), got[t].data.size()), Fnv1a(*memory->Frame(0, t))) << t;
  }
  const ServedCameraStats stats = server.Stats(0);
  EXPECT_EQ(stats.triggers_skipped, 0u);
  EXPECT_GE(stats.triggers_sent_late, 3u);
  EXPECT_EQ(stats.frames_sent, static_cast<uint64_t>(n));
}

// The camera's thread can be late by many periods on a loaded machine; past the end, a pause on
// one stream must not be taken for a new client (which used to get a black frame stamped 0).
TEST(CameraServer, PauseOnTheSameStreamPastTheEndSendsNothing) {
  const int n = 3;
  auto frames = RandomFrames(1, n, 64, 48, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"PAUSE", "127.0.0.7", 64, 48, config::MONO8}}, frames, {25.0, false});
  ArvCamera* camera = Open("127.0.0.7");
  ASSERT_NE(camera, nullptr);
  ArvStream* stream = OpenGigeStream(camera, 4, nullptr);
  ASSERT_NE(stream, nullptr);
  std::vector<TimeNs> stamps;
  // Stops at the deadline or, with `stop_at_end`, once every frame has arrived and the server
  // is past its end (Finished() alone can come before the last frame is popped).
  auto pop_until = [&](gint64 deadline_us, bool stop_at_end) {
    while (g_get_monotonic_time() < deadline_us &&
           !(stop_at_end && stamps.size() >= static_cast<size_t>(n) && server.Finished())) {
      ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, 20000);
      if (b == nullptr) continue;
      if (arv_buffer_get_status(b) == ARV_BUFFER_STATUS_SUCCESS) {
        stamps.push_back(static_cast<TimeNs>(arv_buffer_get_timestamp(b)));
      }
      arv_stream_push_buffer(stream, b);
    }
  };
  arv_camera_start_acquisition(camera, nullptr);
  pop_until(g_get_monotonic_time() + 3'000'000, true);
  ASSERT_TRUE(server.Finished());
  // The pause, ten periods long: the scenario, not a wait for something.
  arv_camera_stop_acquisition(camera, nullptr);
  g_usleep(400'000);
  arv_camera_start_acquisition(camera, nullptr);
  pop_until(g_get_monotonic_time() + 300'000, false);
  arv_camera_stop_acquisition(camera, nullptr);
  g_object_unref(stream);
  g_object_unref(camera);
  ASSERT_EQ(stamps.size(), static_cast<size_t>(n));
  for (int t = 0; t < n; ++t) EXPECT_EQ(stamps[t], kFirstStamp + t * kPeriod) << t;
  EXPECT_EQ(server.Stats(0).black_frames, 0u);
}

// start_together with a camera whose client never comes: the one that streams sends untriggered
// frames (black, stamped 0) until the timeout, then the bed from trigger 0.
TEST(CameraServer, StartTogetherWaitsForTheOtherCamerasUntilItsTimeout) {
  const int n = 20;
  auto frames = RandomFrames(2, n, 64, 48, CV_8UC1, kPeriod, kFirstStamp);
  ServerOptions options{kRate, true};
  options.start_together = true;
  options.start_together_timeout_s = 0.3;
  CameraServer server({{"WAIT0", "127.0.0.2", 64, 48, config::MONO8},
                       {"WAIT1", "127.0.0.3", 64, 48, config::MONO8}},
                      frames, options);
  ArvCamera* camera = Open("127.0.0.2");
  ASSERT_NE(camera, nullptr);
  const std::vector<Received> got = Capture(camera, 30, 5.0);
  g_object_unref(camera);
  ASSERT_EQ(got.size(), 30u);
  size_t untriggered = 0;
  while (untriggered < got.size() && got[untriggered].stamp_ns == 0) ++untriggered;
  // 0.3 s at 50 Hz, and the lead to trigger 0.
  EXPECT_GE(untriggered, 10u);
  EXPECT_LE(untriggered, 25u);
  for (size_t i = 0; i < untriggered; ++i) {
    EXPECT_TRUE(std::all_of(got[i].data.begin(), got[i].data.end(), [](uint8_t v) { return v == 0; })) << i;
  }
  ASSERT_LT(untriggered, got.size());
  EXPECT_EQ(got[untriggered].stamp_ns, kFirstStamp) << "the first triggered frame is trigger 0";
  EXPECT_EQ(Fnv1a(got[untriggered].data.data(), got[untriggered].data.size()), Fnv1a(*frames->Frame(0, 0)));
  for (size_t i = untriggered + 1; i < got.size(); ++i) {
    EXPECT_GT(got[i].stamp_ns, got[i - 1].stamp_ns) << i;
  }
  EXPECT_EQ(server.Stats(0).untriggered_frames, untriggered);
  ASSERT_TRUE(server.FirstTriggerStamp().has_value());
}

// Lockstep: every released trigger arrives once, carrying the provider's stamp, within about a
// millisecond of its release; nothing comes between releases; a dropped frame never arrives; a new
// stream starts at the newest released trigger.
TEST(CameraServer, LockstepSendsEachReleasedTriggerOnceAndNothingElse) {
  const int n = 8;
  std::vector<TimeNs> stamps;
  for (int t = 0; t < n; ++t) stamps.push_back(kFirstStamp + t * kPeriod + t * t);  // irregular
  auto frames = std::make_shared<InMemoryFrames>(1, stamps);
  for (int t = 0; t < n; ++t) {
    if (t != 3) frames->Set(0, t, cv::Mat(48, 64, CV_8UC1, cv::Scalar(t)));
  }
  ServerOptions options{kRate, false};
  options.lockstep = true;
  CameraServer server({{"STEP", "127.0.0.8", 64, 48, config::MONO8}}, frames, options);
  EXPECT_EQ(server.Delivers(2), std::vector<bool>{true});
  EXPECT_EQ(server.Delivers(3), std::vector<bool>{false});
  ArvCamera* camera = Open("127.0.0.8");
  ASSERT_NE(camera, nullptr);
  GError* error = nullptr;
  ArvStream* stream = OpenGigeStream(camera, 8, &error);
  ASSERT_NE(stream, nullptr);
  arv_camera_start_acquisition(camera, nullptr);
  auto pop = [&](gint64 timeout_us) -> std::optional<std::pair<TimeNs, int>> {
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, timeout_us);
    if (b == nullptr) return std::nullopt;
    const auto stamp = static_cast<TimeNs>(arv_buffer_get_timestamp(b));
    const int value = static_cast<const uint8_t*>(arv_buffer_get_data(b, nullptr))[0];
    arv_stream_push_buffer(stream, b);
    return std::make_pair(stamp, value);
  };
  // Before any release: one untriggered frame (stamp 0) shows the camera alive, then nothing.
  const auto first = pop(2'000'000);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->first, 0);
  EXPECT_TRUE(server.AllStreamed());
  EXPECT_FALSE(pop(200'000)) << "a frame without a release";
  for (int t = 0; t < n; ++t) {
    server.Release(t);
    const auto got = pop(t == 3 ? 200'000 : 2'000'000);
    if (t == 3) {
      EXPECT_FALSE(got) << "the dropped frame arrived";
      continue;
    }
    ASSERT_TRUE(got) << "trigger " << t;
    EXPECT_EQ(got->first, stamps[t]);
    EXPECT_EQ(got->second, t);
    EXPECT_FALSE(pop(50'000)) << "trigger " << t << " twice";
  }
  arv_camera_stop_acquisition(camera, nullptr);
  g_object_unref(stream);
  g_object_unref(camera);
  EXPECT_EQ(server.Stats(0).frames_sent, static_cast<uint64_t>(n - 1));
  EXPECT_EQ(server.Stats(0).frames_dropped, 1u);

  // A new client's stream starts at the newest released trigger (a restarted camera node gets
  // the frame its predecessor may have lost). It clears the triggers, as camera_node does.
  camera = Open("127.0.0.8");
  ASSERT_NE(camera, nullptr);
  arv_camera_clear_triggers(camera, nullptr);
  stream = OpenGigeStream(camera, 8, &error);
  ASSERT_NE(stream, nullptr);
  arv_camera_start_acquisition(camera, nullptr);
  const auto again = pop(2'000'000);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->first, stamps[n - 1]);
  arv_camera_stop_acquisition(camera, nullptr);
  g_object_unref(stream);
  g_object_unref(camera);
}

TEST(CameraServer, StoppedCameraVanishesAndComesBack) {
  auto frames = RandomFrames(1, 4, 64, 48, CV_8UC1, kPeriod);
  CameraServer server({{"STOP", "127.0.0.8", 64, 48, config::MONO8}}, frames, {kRate, true});
  server.StopCamera(0);
  EXPECT_FALSE(server.IsRunning(0));
  GError* error = nullptr;
  ArvCamera* gone = arv_camera_new("127.0.0.8", &error);
  EXPECT_EQ(gone, nullptr);
  g_clear_error(&error);
  server.StartCamera(0);
  ArvCamera* back = Open("127.0.0.8");
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(Capture(back, 2, 5.0).size(), 2u);
  g_object_unref(back);
}

TEST(CameraServer, AddressNotOnAnInterfaceIsAClearError) {
  auto frames = RandomFrames(1, 1, 64, 48, CV_8UC1, kPeriod);
  try {
    CameraServer server({{"NOPE", "10.254.254.254", 64, 48, config::MONO8}}, frames, {kRate, true});
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("10.254.254.254' is not on a local interface"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(CameraServer({{"", "127.0.0.2", 64, 48, config::MONO8}}, frames, {kRate, true}),
               std::invalid_argument);
  EXPECT_THROW(CameraServer({{"X", "127.0.0.2", 64, 48, config::MONO8}}, frames, {0.0, true}),
               std::invalid_argument);
  ServerOptions no_timeout{kRate, true};
  no_timeout.start_together_timeout_s = 0;
  EXPECT_THROW(CameraServer({{"X", "127.0.0.2", 64, 48, config::MONO8}}, frames, no_timeout),
               std::invalid_argument);
}

TEST(InProcessCamera, FakeInterfaceDeliversTheServedFrames) {
  auto frames = RandomFrames(1, 6, 640, 480, CV_8UC1, kPeriod, kFirstStamp);
  InProcessCamera fake({"INPROC", "", 640, 480, config::MONO8}, frames, 0, {kRate, true});
  const std::vector<Received> got = Capture(fake.camera(), 4, 5.0);
  ASSERT_EQ(got.size(), 4u);
  for (const Received& r : got) {
    ASSERT_EQ(r.status, ARV_BUFFER_STATUS_SUCCESS);
    ASSERT_EQ(r.width, 640);
    ASSERT_GE(r.data.size(), 640u * 480u);
    EXPECT_EQ(Fnv1a(r.data.data(), 640 * 480), Fnv1a(*frames->Frame(0, TriggerOf(r.stamp_ns, 6))));
  }
  EXPECT_GE(fake.Stats().frames_sent, 4u);
}

// A dataset in the simulator's format, written here until the simulator writes its own.
class TinyDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gige_dataset_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "cam0");
    std::filesystem::create_directories(dir_ / "cam1");
    std::ofstream(dir_ / "rig.pbtxt") << R"(
camera { id: "cam0" dataset { path: "." realtime: true } width_px: 64 height_px: 48
  pixel_format: BAYER_RG8
  intrinsics { fx_px: 50 fy_px: 50 cx_px: 32 cy_px: 24 distortion: [0, 0, 0, 0, 0] }
  T_rig_cam { translation_m { x: 0 y: 0 z: 0.6 } rotation { w: 0 x: 1 y: 0 z: 0 } } }
camera { id: "cam1" dataset { path: "." realtime: true } width_px: 64 height_px: 48
  pixel_format: RGB8
  intrinsics { fx_px: 50 fy_px: 50 cx_px: 32 cy_px: 24 distortion: [0, 0, 0, 0, 0] }
  T_rig_cam { translation_m { x: 0.1 y: 0 z: 0.6 } rotation { w: 0 x: 1 y: 0 z: 0 } } }
ground_region { x_min_m: -0.2 x_max_m: 0.2 y_min_m: -0.2 y_max_m: 0.2 resolution_m_per_px: 0.001 }
harvest_window { min_height_m: 0.2 max_height_m: 0.25 }
cutter { x_m: -0.5 cut_height_m: 0.02 cycle_time_s: 0.5 }
trigger_rate_hz: 50
)";
    std::ofstream csv(dir_ / "frames.csv");
    csv << "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz\n";
    for (int i = 0; i < 3; ++i) {
      csv << i << "," << kFirstStamp + i * kPeriod << ",0,0,0,1,0,0,0\n";
      char name[16];
      std::snprintf(name, sizeof name, "%06d.png", i);
      cv::imwrite((dir_ / "cam0" / name).string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(10 + i)));
      if (i != 1) {  // cam1 dropped frame 1
        cv::imwrite((dir_ / "cam1" / name).string(),
                    cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3 + i)));  // B, G, R in the file
      }
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(TinyDataset, LoadsRigStampsAndFramesWithDroppedOnesMissing) {
  const LoadedDataset d = LoadDataset(dir_.string());
  ASSERT_EQ(d.rig.camera_size(), 2);
  ASSERT_EQ(d.frames->TriggerCount(), 3);
  EXPECT_EQ(d.frames->TriggerStamp(2), kFirstStamp + 2 * kPeriod);
  EXPECT_EQ(d.frames->Frame(0, 2)->at<uint8_t>(5, 5), 12);
  EXPECT_EQ(d.frames->Frame(1, 1), nullptr);
  const cv::Vec3b rgb = d.frames->Frame(1, 2)->at<cv::Vec3b>(0, 0);
  EXPECT_EQ(rgb, cv::Vec3b(5, 2, 1)) << "R, G, B order as on the wire";
}

TEST_F(TinyDataset, WrongChannelCountNamesTheFile) {
  cv::imwrite((dir_ / "cam0" / "000001.png").string(), cv::Mat(48, 64, CV_8UC3));
  try {
    LoadDataset(dir_.string());
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/000001.png: expected 64x48 8-bit with 1 channel"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(TinyDataset, ServedDatasetReachesAClientWithTheRecordedStamps) {
  LoadedDataset d = LoadDataset(dir_.string());
  CameraServer server({{"cam0", "127.0.0.5", 64, 48, config::BAYER_RG8},
                       {"cam1", "127.0.0.6", 64, 48, config::RGB8}},
                      d.frames, {50.0, false});
  ArvCamera* camera = Open("127.0.0.6");
  ASSERT_NE(camera, nullptr);
  const std::vector<Received> got = Capture(camera, 5, 1.0);
  g_object_unref(camera);
  ASSERT_EQ(got.size(), 2u) << "frame 1 of cam1 was dropped";
  EXPECT_EQ(got[0].stamp_ns, kFirstStamp);
  EXPECT_EQ(got[1].stamp_ns, kFirstStamp + 2 * kPeriod);
  EXPECT_EQ(got[1].format, ARV_PIXEL_FORMAT_RGB_8_PACKED);
  ASSERT_EQ(got[1].data.size(), 64u * 48u * 3u);
  EXPECT_EQ(got[1].data[0], 5);  // R
  EXPECT_EQ(got[1].data[2], 1);  // B
}

// A simulated camera cannot resend a packet, and its sender pauses mid-frame on a busy host: the
// frame retention the rig asks for must reach the stream (sim_serve --print-rig asks for 60 s in
// lockstep, against Aravis's 0.1 s).
TEST(GigeStream, TakesTheFrameRetentionItIsGiven) {
  auto frames = RandomFrames(1, 1, 64, 48, CV_8UC1, kPeriod, kFirstStamp);
  CameraServer server({{"RETAIN", "127.0.0.8", 64, 48, config::MONO8}}, frames, {25.0, false});
  ArvCamera* camera = Open("127.0.0.8");
  ASSERT_NE(camera, nullptr);
  auto retention_us = [&](double retention_s) {
    ArvStream* stream = OpenGigeStream(camera, 2, nullptr, nullptr, retention_s);
    guint us = 0;
    if (stream != nullptr) g_object_get(stream, "frame-retention", &us, nullptr);
    if (stream != nullptr) g_object_unref(stream);
    return us;
  };
  EXPECT_EQ(retention_us(0), 100'000u) << "Aravis's default";
  EXPECT_EQ(retention_us(2.5), 2'500'000u);
  g_object_unref(camera);
}

}  // namespace
}  // namespace asparagus::sim::gige
