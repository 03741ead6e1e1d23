// Writes the binary seeds of fuzz/corpus/: for msg_fuzzer and ground_tile_fuzzer one valid sample
// of each topic but the ground image (too large) and the diagnostics, made with the converters from
// contracts that pass the shipped configuration's checks, serialized as Fast DDS sends it; for
// mcap_fuzzer small recordings by our writer; for calib_state_fuzzer a state file as calib_node
// persists it; for frame_recording_fuzzer frame recordings as camera_node writes them and one
// recorded frame message. The other seeds are written by hand.
//   build/fuzz/bin/seed_writer fuzz/corpus
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "calib_node/calibration.h"
#include "camera_node/capture/frame_recording.h"
#include "common/contract_msgs.h"
#include "common/feature_msgs.h"
#include "common/frame_msgs.h"
#include "common/msg_conversions.h"
#include "common/rig.h"
#include "common/topics.h"
#include "fuzz/message_decoding.h"
#include "recording/mcap.h"

namespace {

using namespace asparagus;
namespace fs = std::filesystem;

template <class Topic>
void Write(const fs::path& dir, const std::string& name, const typename Topic::PubSubType::type& sample,
           bool with_topic_byte) {
  typename Topic::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(const_cast<void*>(
      static_cast<const void*>(&sample)))());
  if (!type.serialize(const_cast<void*>(static_cast<const void*>(&sample)), &payload)) throw std::runtime_error(name);
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  if (with_topic_byte) out.put(static_cast<char>(fuzz::TopicIndex(Topic::kName)));
  out.write(reinterpret_cast<const char*>(payload.data), payload.length);
}

GroundTile Tile(const config::Rig& rig) {
  const GroundGrid grid = ToTileGrid(rig.ground_region());
  GroundTile t;
  t.camera_id = rig.camera(0).id();
  t.trigger_stamp_ns = 1'700'000'000'000'000'000;
  t.frame_index = 7;
  t.grid = {grid.origin_x_m + 40 * grid.resolution_m_per_px, grid.origin_y_m + 30 * grid.resolution_m_per_px,
            grid.resolution_m_per_px, 40, 30};
  t.camera_position_rig = {0.1, -0.3, 0.6};
  t.probability = cv::Mat(30, 40, CV_8UC1, cv::Scalar(0));
  t.probability(cv::Rect(18, 4, 4, 22)).setTo(230);  // one spear's arm
  for (int v = 0; v < 30; ++v) t.footprint.spans.push_back({static_cast<uint16_t>(v), 0, 40});
  t.working_threshold = 128;
  return t;
}

HypothesisArray Hypotheses() {
  HypothesisArray a;
  a.trigger_stamp_ns = 1'700'000'000'000'000'000;
  a.camera_ids = {"cam0", "cam1", "cam2"};
  Hypothesis h;
  h.base_rig = {0.05, 0.02};
  h.base_covariance_m2 << 4e-6, 1e-7, 1e-7, 9e-6;
  h.stem_length_m = 0.22;
  h.stem_length_variance_m2 = 3e-5;
  h.score = 0.4;
  h.camera_ids = {"cam0", "cam1"};
  a.hypotheses = {h, h};
  a.hypotheses[1].base_rig = {-0.08, 0.1};
  a.hypotheses[1].stem_length_is_lower_bound = true;
  return a;
}

// Version 3 of the rig's nominal poses, as calib_node would publish it.
RigCalibration Calibration(const config::Rig& rig) {
  calib::Calibration c = calib::NominalCalibration(rig);
  c.version = 3;
  return calib::ToRigCalibration(c, rig, 0);
}

CameraFeatures Features(const config::Camera& camera) {
  CameraFeatures f;
  f.camera_id = camera.id();
  f.stamp_ns = 1'700'000'000'000'000'000;
  f.image_width_px = static_cast<int>(camera.width_px());
  f.image_height_px = static_cast<int>(camera.height_px());
  f.keypoints = {{100.5f, 80.25f, 31.f, 1.2f, 0.002f}, {400.f, 300.f, 31.f, -0.4f, 0.001f}};
  f.descriptors = cv::Mat(2, 32, CV_8UC1);
  for (int i = 0; i < 64; ++i) f.descriptors.data[i] = static_cast<uint8_t>(37 * i);
  return f;
}

// Small recordings, one per chunk compression, several chunks each.
void WriteMcap(const fs::path& dir) {
  namespace mcap = recording::mcap;
  struct Sink : mcap::ByteSink {
    std::string bytes;
    void Write(const uint8_t* d, size_t n) override { bytes.append(reinterpret_cast<const char*>(d), n); }
    void Truncate(uint64_t n) override { bytes.resize(n); }
  };
  fs::create_directories(dir);
  for (mcap::Compression c : {mcap::Compression::kNone, mcap::Compression::kLz4, mcap::Compression::kZstd}) {
    Sink sink;
    mcap::WriterOptions o;
    o.compression = c;
    o.chunk_size_bytes = 300;
    mcap::Writer w(sink, o);
    const uint16_t schema = w.AddSchema("a::T", "omgidl", "module a { struct T { uint8 x; }; };");
    const uint16_t channel = w.AddChannel(schema, "rt/t", "cdr", {{"k", "v"}});
    for (uint8_t i = 0; i < 20; ++i) {
      const uint8_t data[8] = {0, 1, 0, 0, i, i, i, i};
      w.Write(mcap::Message{channel, i, 1000u + i, 1000u + i, data, sizeof data});
    }
    w.Close();
    std::ofstream(dir / ("seed_" + std::string(mcap::CompressionOption(c)) + ".mcap"), std::ios::binary) << sink.bytes;
  }
}

// frame_recording_fuzzer's camera (cam0, 16 x 12 BayerRG8): recordings of 6 frames, one per
// compression, a chunk every 2 frames, and one frame's message.
void WriteFrameRecordings(const fs::path& dir) {
  namespace mcap = recording::mcap;
  fs::create_directories(dir);
  Frame frame;
  frame.camera_id = "cam0";
  frame.pixel_format = config::BAYER_RG8;
  frame.raw = cv::Mat(12, 16, CV_8UC1);
  for (mcap::Compression c : {mcap::Compression::kNone, mcap::Compression::kLz4, mcap::Compression::kZstd}) {
    camera::FrameRecorderOptions o;
    o.compression = c;
    o.chunk_size_bytes = 2 * 16 * 12;
    camera::FrameRecorder recorder("cam0", o, (dir / ("frames_" + std::string(mcap::CompressionOption(c)) + ".mcap")).string());
    for (int i = 0; i < 6; ++i) {
      frame.trigger_stamp_ns = 1'700'000'000'000'000'000 + i * 18'000'000;
      frame.frame_index = i;
      frame.raw = cv::Mat(12, 16, CV_8UC1, cv::Scalar(40 * i));  // a new image: the recorder holds the pixels
      recorder.Record(frame);
    }
    recorder.Stop();
  }
  std::vector<uint8_t> bytes;
  SerializeFrame(frame, &bytes);
  std::ofstream(dir / "frame.cdr", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: seed_writer CORPUS_DIR\n");
    return 2;
  }
  const fs::path top = argv[1];
  const config::Rig rig = LoadRig(ASPARAGUS_SOURCE_DIR "/deploy/config/rig.pbtxt");
  const fs::path msgs = top / "msg_fuzzer";
  Write<topics::GroundTiles>(top / "ground_tile_fuzzer", "tile.cdr", ToMsg(Tile(rig)), false);
  Write<topics::GroundTiles>(msgs, "ground_tile.cdr", ToMsg(Tile(rig)), true);
  Write<topics::Hypotheses>(msgs, "hypotheses.cdr", ToMsg(Hypotheses()), true);
  HarvestTarget target;
  target.trigger_stamp_ns = 1'700'000'000'000'000'000;
  target.track_id = 12;
  target.decision = Decision::kHarvest;
  target.cut_point_rig = {0.2, 0.01, 0.02};
  target.expected_at_cutter_ns = target.trigger_stamp_ns + 400'000'000;
  target.reachable = true;
  Write<topics::HarvestTargets>(msgs, "harvest_target.cdr", ToMsg(target), true);
  TrackArray tracks;
  tracks.trigger_stamp_ns = target.trigger_stamp_ns;
  tracks.tracks.resize(2);
  tracks.tracks[0].id = 4;
  tracks.tracks[1].id = 5;
  tracks.tracks[1].state = TrackState::kConfirmed;
  Write<topics::Tracks>(msgs, "tracks.cdr", ToMsg(tracks), true);
  Write<topics::Calibration>(msgs, "calibration.cdr", ToMsg(Calibration(rig)), true);
  Odometry odometry;
  odometry.stamp_ns = target.trigger_stamp_ns - 5'000'000;
  odometry.velocity_rig_m_s = {0.5, 0.002};
  odometry.yaw_rate_variance_rad2_s2 = 1e-4;
  Write<topics::Odometry>(msgs, "odometry.cdr", ToMsg(odometry), true);
  Write<topics::CalibFeatures>(msgs, "calib_features.cdr", ToMsg(Features(rig.camera(1))), true);
  asparagus_msgs::msg::Trigger trigger;
  trigger.header().stamp(ToMsgTime(target.trigger_stamp_ns));
  trigger.index(9);
  trigger.camera_ids({"cam0", "cam2"});
  Write<topics::Triggers>(msgs, "trigger.cdr", trigger, true);
  asparagus_msgs::msg::Progress progress;
  progress.node("fusion_node");
  progress.calibration_version(2);
  progress.inputs(30);
  progress.outputs(10);
  Write<topics::Progress>(msgs, "progress.cdr", progress, true);
  WriteMcap(top / "mcap_fuzzer");
  WriteFrameRecordings(top / "frame_recording_fuzzer");
  calib::Calibration state = calib::NominalCalibration(rig);
  state.version = 3;
  fs::create_directories(top / "calib_state_fuzzer");
  std::ofstream(top / "calib_state_fuzzer" / "state.pbtxt") << calib::SaveCalibration(state);
  return 0;
}
