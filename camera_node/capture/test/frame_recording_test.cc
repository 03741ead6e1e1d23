// camera_node/capture/frame_recording.h without files: frames recorded into memory come back from
// the recording as they went in; a full "disk" stops the recording with a readable file; a file
// cut short gives its complete chunks' frames; a corrupt or foreign recording, one cut short before
// its first chunk, another camera's, or a frame that is not the camera's configuration is a
// kFailed source naming the file and the reason; in lockstep a frame waits for its trigger.
#include "camera_node/capture/frame_recording.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "recording/mcap.h"
#include "recording/test/memory_sink.h"

namespace asparagus::camera {
namespace {

namespace mcap = recording::mcap;
using recording::testing::MemorySink;
using recording::testing::SharedSink;

constexpr TimeNs kFirstStamp = 1'700'000'000'000'000'000;
constexpr TimeNs kPeriod = 18'181'818;  // 55 Hz

config::Camera Camera(const std::string& id = "cam0", int w = 64, int h = 48,
                      config::PixelFormat format = config::BAYER_RG8) {
  config::Camera c;
  c.set_id(id);
  c.set_width_px(w);
  c.set_height_px(h);
  c.set_pixel_format(format);
  return c;
}

std::vector<Frame> RandomFrames(const config::Camera& camera, int n) {
  std::mt19937 rng(11);
  std::vector<Frame> frames;
  for (int i = 0; i < n; ++i) {
    Frame f;
    f.camera_id = camera.id();
    f.trigger_stamp_ns = kFirstStamp + i * kPeriod;
    f.frame_index = 100 + 2 * static_cast<uint64_t>(i);  // gaps: what the camera numbered
    f.pixel_format = camera.pixel_format();
    f.raw = cv::Mat(static_cast<int>(camera.height_px()), static_cast<int>(camera.width_px()),
                    camera.pixel_format() == config::RGB8 ? CV_8UC3 : CV_8UC1);
    for (size_t k = 0; k < f.raw.total() * f.raw.elemSize(); ++k) f.raw.data[k] = static_cast<uint8_t>(rng());
    frames.push_back(f);
  }
  return frames;
}

// The bytes of a recording of `frames` (and the recorder's figures).
std::vector<uint8_t> Record(const std::string& camera_id, const std::vector<Frame>& frames, FrameRecorderOptions options = {},
                            size_t capacity = SIZE_MAX, FrameRecordingStats* stats = nullptr) {
  auto sink = std::make_shared<MemorySink>(capacity, capacity != SIZE_MAX);
  FrameRecorder recorder(camera_id, options, [sink](int) { return std::make_unique<SharedSink>(sink); });
  for (const Frame& f : frames) recorder.Record(f);
  recorder.Stop();
  if (stats) *stats = recorder.Stats();
  return sink->Copy();
}

std::unique_ptr<RecordingReplay> Replay(const config::Camera& camera, const std::vector<uint8_t>& bytes, bool realtime = false,
                                        bool lockstep = false) {
  return std::make_unique<RecordingReplay>(camera, "rec.mcap", std::make_unique<mcap::MemorySource>(bytes.data(), bytes.size()),
                                           realtime, lockstep);
}

std::vector<Frame> TakeAll(FrameSource& source) {
  std::vector<Frame> out;
  while (auto f = source.Next(kPeriod)) out.push_back(std::move(*f));
  return out;
}

bool SamePixels(const Frame& a, const Frame& b) {
  return a.raw.size() == b.raw.size() && a.raw.type() == b.raw.type() &&
         std::memcmp(a.raw.data, b.raw.data, a.raw.total() * a.raw.elemSize()) == 0;
}

TEST(FrameRecordingTest, RecordedFramesComeBackWithTheirStampsIndexesAndBytesInEachCompression) {
  const config::Camera camera = Camera();
  const std::vector<Frame> frames = RandomFrames(camera, 40);
  for (mcap::Compression c : {mcap::Compression::kNone, mcap::Compression::kLz4, mcap::Compression::kZstd}) {
    FrameRecorderOptions options;
    options.compression = c;
    options.chunk_size_bytes = 20'000;  // about 6 frames a chunk
    FrameRecordingStats stats;
    const std::vector<uint8_t> bytes = Record("cam0", frames, options, SIZE_MAX, &stats);
    EXPECT_EQ(stats.recorded, 40u);
    EXPECT_EQ(stats.dropped, 0u);
    EXPECT_FALSE(stats.error);
    mcap::MemorySource source(bytes.data(), bytes.size());
    const mcap::Summary summary = mcap::ReadSummary(source);
    ASSERT_EQ(summary.channels.size(), 1u);
    const mcap::Channel& channel = summary.channels.begin()->second;
    EXPECT_EQ(channel.topic, "camera_frames/cam0");
    EXPECT_EQ(channel.message_encoding, "cdr");
    EXPECT_EQ(channel.metadata.at("camera_id"), "cam0");
    EXPECT_EQ(summary.schemas.at(channel.schema_id).name, "asparagus_msgs::msg::CameraFrame");
    EXPECT_EQ(summary.schemas.at(channel.schema_id).encoding, "omgidl");
    EXPECT_GE(summary.chunks.size(), 6u);
    EXPECT_EQ(summary.statistics->message_count, 40u);

    auto replay = Replay(camera, bytes);
    const std::vector<Frame> got = TakeAll(*replay);
    EXPECT_EQ(replay->Status().state, CaptureState::kFinished) << replay->Status().last_error;
    EXPECT_EQ(replay->Status().frames, 40u);
    ASSERT_EQ(got.size(), frames.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].camera_id, "cam0");
      EXPECT_EQ(got[i].trigger_stamp_ns, frames[i].trigger_stamp_ns) << i;
      EXPECT_EQ(got[i].frame_index, frames[i].frame_index) << i;
      EXPECT_EQ(got[i].pixel_format, config::BAYER_RG8);
      EXPECT_TRUE(SamePixels(got[i], frames[i])) << i;
    }
  }
}

TEST(FrameRecordingTest, AFullDiskStopsTheRecordingWithTheReasonAndAReadableFile) {
  const config::Camera camera = Camera();
  FrameRecorderOptions options;
  options.compression = mcap::Compression::kNone;
  options.chunk_size_bytes = 10'000;  // 3 frames of 3 KB a chunk
  FrameRecordingStats stats;
  const std::vector<uint8_t> bytes = Record("cam0", RandomFrames(camera, 40), options, 40'000, &stats);
  ASSERT_TRUE(stats.error);
  // The sink refuses the room for a chunk as fallocate does on a full disk.
  EXPECT_NE(stats.error->find("memory sink: cannot reserve"), std::string::npos) << *stats.error;
  EXPECT_GT(stats.dropped, 0u);
  EXPECT_EQ(stats.recorded + stats.dropped, 40u);
  // The file ends with its complete chunks and a summary: every frame in it is readable.
  auto replay = Replay(camera, bytes);
  const std::vector<Frame> got = TakeAll(*replay);
  EXPECT_EQ(replay->Status().state, CaptureState::kFinished) << replay->Status().last_error;
  EXPECT_GE(got.size(), 3u);  // a chunk at least
  EXPECT_LE(got.size(), stats.recorded);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].trigger_stamp_ns, kFirstStamp + static_cast<TimeNs>(i) * kPeriod);
}

// A camera node restarted after a crash records past the files there: they hold its frames before.
TEST(FrameRecordingTest, AFileThatExistsIsKeptAndTheRecordingGoesOnPastIt) {
  char pattern[] = "/tmp/frame_recording_test.XXXXXX";
  ASSERT_NE(mkdtemp(pattern), nullptr);
  const std::filesystem::path dir(pattern);
  const std::string path = (dir / "cam0.mcap").string();
  EXPECT_EQ(FrameRecorder::FreePath(path), path);
  std::ofstream(path) << "frames before the crash";
  EXPECT_EQ(FrameRecorder::FreePath(path), (dir / "cam0_001.mcap").string());
  std::ofstream(dir / "cam0_001.mcap") << "and after the first restart";
  EXPECT_EQ(FrameRecorder::FreePath(path), (dir / "cam0_002.mcap").string());
  std::filesystem::remove_all(dir);
}

TEST(FrameRecordingTest, AFrameThatDoesNotMatchItsPixelFormatIsDroppedAndCounted) {
  const config::Camera camera = Camera();
  std::vector<Frame> frames = RandomFrames(camera, 3);
  frames[1].raw = cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3));  // BAYER_RG8 is one channel
  FrameRecordingStats stats;
  const std::vector<uint8_t> bytes = Record("cam0", frames, {}, SIZE_MAX, &stats);
  EXPECT_EQ(stats.recorded, 2u);
  EXPECT_EQ(stats.dropped, 1u);
  EXPECT_EQ(TakeAll(*Replay(camera, bytes)).size(), 2u);
}

// The reason a source gives for a recording it cannot replay ("" when it replays it whole).
std::string Failure(const config::Camera& camera, const std::vector<uint8_t>& bytes) {
  auto replay = Replay(camera, bytes);
  TakeAll(*replay);
  const CaptureStatus s = replay->Status();
  if (s.state == CaptureState::kFinished) return "";
  EXPECT_EQ(s.state, CaptureState::kFailed);
  EXPECT_EQ(s.last_error.rfind("rec.mcap: ", 0), 0u) << s.last_error;
  return s.last_error;
}

TEST(FrameRecordingTest, AFileCutShortGivesItsCompleteChunksAndABadOneFailsNamingTheFileAndReason) {
  const config::Camera camera = Camera();
  FrameRecorderOptions options;
  options.compression = mcap::Compression::kNone;  // a changed byte is then a CRC mismatch
  options.chunk_size_bytes = 10'000;
  const std::vector<uint8_t> bytes = Record("cam0", RandomFrames(camera, 12), options);
  ASSERT_EQ(Failure(camera, bytes), "");
  // Cut short before its first chunk: nothing to replay, named by offset.
  for (size_t n : {size_t{0}, size_t{7}}) {
    const std::string why = Failure(camera, std::vector<uint8_t>(bytes.begin(), bytes.begin() + static_cast<long>(n)));
    EXPECT_NE(why.find("offset"), std::string::npos) << n << ": " << why;
  }
  // Cut short later (a camera node killed, a full disk): the frames of its complete chunks, said.
  for (size_t n : {bytes.size() / 2, bytes.size() - 1}) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));  // the source reads it
    auto replay = Replay(camera, cut);
    const size_t frames = TakeAll(*replay).size();
    EXPECT_EQ(replay->Status().state, CaptureState::kFinished) << n;
    EXPECT_NE(replay->Status().last_error.find("rec.mcap: cut short ("), std::string::npos) << replay->Status().last_error;
    if (n == bytes.size() - 1) {
      EXPECT_EQ(frames, 12u) << "every chunk is complete";
    } else {
      EXPECT_GT(frames, 0u);
      EXPECT_LT(frames, 12u);
    }
  }
  // A byte of a chunk's frames changed: that chunk's CRC, when its frames are read.
  std::vector<uint8_t> corrupt = bytes;
  mcap::MemorySource source(bytes.data(), bytes.size());
  const mcap::ChunkIndex chunk = mcap::ReadSummary(source).chunks.at(1);
  corrupt[chunk.chunk_start_offset + chunk.chunk_length - 100] ^= 0x01;
  auto replay = Replay(camera, corrupt);
  const size_t before = TakeAll(*replay).size();
  EXPECT_GT(before, 0u);  // the first chunk's frames came out
  EXPECT_EQ(replay->Status().state, CaptureState::kFailed);
  EXPECT_NE(replay->Status().last_error.find("CRC"), std::string::npos) << replay->Status().last_error;
  // Not MCAP at all.
  const std::string text = "camera frames, honestly";
  const std::string foreign = Failure(camera, std::vector<uint8_t>(text.begin(), text.end()));
  EXPECT_NE(foreign.find("offset "), std::string::npos) << foreign;
}

TEST(FrameRecordingTest, ARecordingWithoutThisCamerasChannelOrWithAnotherTypeFails) {
  const config::Camera camera = Camera("cam0");
  const std::string other = Failure(camera, Record("cam1", RandomFrames(Camera("cam1"), 2)));
  EXPECT_NE(other.find("no channel camera_frames/cam0 (camera cam0's frames); it has: camera_frames/cam1"), std::string::npos)
      << other;
  // A channel of that name with another schema (a recording of something else).
  MemorySink sink;
  {
    mcap::Writer writer(sink);
    const uint16_t schema = writer.AddSchema("pkg::msg::T", "omgidl", "module pkg { module msg { struct T { uint8 x; }; }; };");
    writer.AddChannel(schema, "camera_frames/cam0", "cdr", {});
    writer.Close();
  }
  const std::string foreign = Failure(camera, sink.Copy());
  EXPECT_NE(foreign.find("channel camera_frames/cam0 is not asparagus_msgs::msg::CameraFrame in cdr (schema 'pkg::msg::T'"),
            std::string::npos)
      << foreign;
}

TEST(FrameRecordingTest, AFrameOfAnotherSizeOrFormatThanTheCamerasFailsTheSourceNamingBoth) {
  const std::vector<uint8_t> bytes = Record("cam0", RandomFrames(Camera("cam0", 64, 48, config::BAYER_RG8), 2));
  const std::string size = Failure(Camera("cam0", 640, 480, config::BAYER_RG8), bytes);
  EXPECT_NE(size.find("frame 100 (trigger 1700000000000000000 ns) is 64x48 BAYER_RG8; camera cam0 is configured 640x480 BAYER_RG8"),
            std::string::npos)
      << size;
  const std::string format = Failure(Camera("cam0", 64, 48, config::MONO8), bytes);
  EXPECT_NE(format.find("is 64x48 BAYER_RG8; camera cam0 is configured 64x48 MONO8"), std::string::npos) << format;
}

TEST(FrameRecordingTest, DecodeRecordedFrameRefusesBytesThatAreNotAFrameOfTheCamera) {
  EXPECT_THROW(DecodeRecordedFrame(Camera(), nullptr, 0), std::invalid_argument);
  const std::vector<uint8_t> junk(64, 0xff);
  EXPECT_THROW(DecodeRecordedFrame(Camera(), junk.data(), junk.size()), std::invalid_argument);
}

TEST(FrameRecordingTest, InLockstepAFrameWaitsForItsTriggersRelease) {
  const config::Camera camera = Camera();
  const std::vector<uint8_t> bytes = Record("cam0", RandomFrames(camera, 3));
  auto replay = Replay(camera, bytes, /*realtime=*/true, /*lockstep=*/true);
  EXPECT_TRUE(replay->PacedByRelease());
  EXPECT_FALSE(replay->Next(kPeriod));
  replay->Release(kFirstStamp);
  auto first = replay->Next(kPeriod);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->trigger_stamp_ns, kFirstStamp);
  EXPECT_FALSE(replay->Next(kPeriod));
  // A release from another thread wakes a waiting Next; one for a later trigger releases the
  // frames before it too.
  std::thread release([&] { replay->Release(kFirstStamp + 2 * kPeriod); });
  auto second = replay->Next(10 * kNsPerSecond);
  release.join();
  ASSERT_TRUE(second);
  EXPECT_EQ(second->trigger_stamp_ns, kFirstStamp + kPeriod);
  auto third = replay->Next(kPeriod);
  ASSERT_TRUE(third);
  EXPECT_FALSE(replay->Next(kPeriod));
  EXPECT_EQ(replay->Status().state, CaptureState::kFinished);
}

TEST(FrameRecordingTest, InRealtimeFramesComeAtTheirRecordedSpacing) {
  const config::Camera camera = Camera();
  const std::vector<uint8_t> bytes = Record("cam0", RandomFrames(camera, 4));
  auto replay = Replay(camera, bytes, /*realtime=*/true);
  EXPECT_FALSE(replay->PacedByRelease());
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(TakeAll(*replay).size(), 4u);
  // The last frame is due 3 periods after the first: never earlier (later on a loaded machine).
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::nanoseconds(3 * kPeriod));
}

}  // namespace
}  // namespace asparagus::camera
