// Frame-to-tile speed of the camera library (issue 4): decode + probability map + ground warp of
// one BayerRG8 frame on one core, the fused chain of asparagus_camera beside the straightforward
// chain of separate OpenCV calls (demosaic, colour conversion, float map, undistort, perspective
// warp), so their ratio is measured in one run.
//
// FramePath: the node's frame path (the shipped LEARNED map and the warp) at the rig's rate, with
// and without recording the raw frames (camera_node/capture/frame_recording.h), so the cost of
// recording on the frame thread is measured beside writing none.
//
//   camera_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <random>
#include <thread>

#include "camera_node/camera_pipeline.h"
#include "camera_node/capture/frame_recording.h"
#include "common/config.h"

namespace asparagus::camera {
namespace {

// A camera 0.6 m above the ground, tilted 20 degrees, seeing about 0.7 m x 0.55 m: its tile at
// 1 mm per pixel is what the node warps every frame.
CameraCalibration BenchCalibration(int width, int height) {
  CameraCalibration c;
  c.camera_id = "cam0";
  c.model.width_px = width;
  c.model.height_px = height;
  c.model.fx_px = c.model.fy_px = 0.95 * width;
  c.model.cx_px = width / 2.0 - 3.5;
  c.model.cy_px = height / 2.0 + 2.0;
  c.model.distortion = {-0.2, 0.06, 0.0008, -0.0005, 0.0};
  c.T_rig_cam = LookAt({0, 0, 0.6}, {0.218, 0, 0});
  return c;
}

GroundGrid BenchRegion() {
  GroundGrid g;
  g.origin_x_m = -0.5;
  g.origin_y_m = -0.6;
  g.resolution_m_per_px = 0.001;
  g.width_px = 1500;
  g.height_px = 1200;
  return g;
}

// Soil with noise and vertical green stripes, as an RGGB mosaic.
Frame BenchFrame(int width, int height, uint32_t seed = 5) {
  Frame f;
  f.camera_id = "cam0";
  f.pixel_format = config::BAYER_RG8;
  f.raw.create(height, width, CV_8UC1);
  std::mt19937 rng(seed);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const bool spear = (x % 97) < 10;
      const int channel = (y % 2 == 0) ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2);
      const int soil[3] = {120, 95, 70}, green[3] = {70, 160, 40};
      f.raw.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(
          (spear ? green : soil)[channel] + static_cast<int>(rng() % 21) - 10);
    }
  return f;
}

config::LearnedModel BenchModel() {
  config::LearnedModel m;
  for (const double w : {-12.0, 0.0, 27.0, 0.0, 0.0, 0.0, 0.0}) m.add_colour_weights(w);
  m.set_ridge_half_width_px(6);
  m.set_ridge_length_px(7);
  m.set_colour_weight(0.6);
  m.set_ridge_weight(1.0);
  m.set_working_threshold(128);
  return m;
}

const config::LearnedModel& FieldModel();

// `field`: LEARNED with the shipped field model instead of the hand model.
void FrameToTile(benchmark::State& state, config::MapMethod method, bool field = false) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const Frame frame = BenchFrame(width, height);
  const config::LearnedModel model = field ? FieldModel() : BenchModel();
  CameraPipeline pipeline(ProbabilityMapper(method, config::MapOptions(), &model),
                          GroundWarp::Build(BenchCalibration(width, height), BenchRegion(),
                                            kMapBinning));
  GroundTile tile;
  for (auto _ : state) {
    pipeline.Process(frame, &tile);
    benchmark::DoNotOptimize(tile.probability.data);
  }
  state.counters["tile_px"] = tile.probability.total();
}

// The straightforward chain for CHROMA (-(Cb + Cr)): every step a separate full-resolution
// OpenCV call, in float where the arithmetic is, then two resamplings.
void StraightforwardChain(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const Frame frame = BenchFrame(width, height);
  const CameraCalibration c = BenchCalibration(width, height);
  const auto warp = GroundWarp::Build(c, BenchRegion(), kMapBinning);  // only for the tile grid
  const GroundGrid& grid = warp->tile_grid();
  cv::Mat K(3, 3, CV_64F), distortion(1, 5, CV_64F);
  const Eigen::Matrix3d k = c.model.K();
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) K.at<double>(r, col) = k(r, col);
  for (int i = 0; i < 5; ++i) distortion.at<double>(i) = c.model.distortion[i];
  const Eigen::Matrix3d M = GroundToImageHomography(k, c.T_rig_cam) * grid.PixelToGround();
  cv::Mat tile_to_image(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) tile_to_image.at<double>(r, col) = M(r, col);
  cv::Mat rgb, ycrcb, channels[3], cr, cb, chroma, map, undistorted, tile;
  const double gain = 4, offset = 8;
  for (auto _ : state) {
    cv::cvtColor(frame.raw, rgb, cv::COLOR_BayerBG2RGB);
    cv::cvtColor(rgb, ycrcb, cv::COLOR_RGB2YCrCb);
    cv::split(ycrcb, channels);
    channels[1].convertTo(cr, CV_32F);
    channels[2].convertTo(cb, CV_32F);
    cv::add(cr, cb, chroma);
    chroma = 256.0 - chroma;  // -(Cb + Cr), grey at 0
    chroma.convertTo(map, CV_8U, gain, -gain * offset);
    cv::undistort(map, undistorted, K, distortion);
    cv::warpPerspective(undistorted, tile, tile_to_image, cv::Size(grid.width_px, grid.height_px),
                        cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
    benchmark::DoNotOptimize(tile.data);
  }
  state.counters["tile_px"] = tile.total();
}

// The shipped field model (soil-normalised table, camera_node/models/learned_field.pbtxt).
const config::LearnedModel& FieldModel() {
  static const config::LearnedModel model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_field.pbtxt");
  return model;
}

void FieldMap(benchmark::State& state) {
  const Frame frame = BenchFrame(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  ProbabilityMapper mapper(config::LEARNED, config::MapOptions(), &FieldModel());
  cv::Mat map;
  for (auto _ : state) {
    mapper.Compute(frame, map);
    benchmark::DoNotOptimize(map.data);
  }
}

// The same map as a straightforward chain of OpenCV calls in float: 2x2 binning (INTER_AREA
// resize of the demosaiced image), log of each channel, the soil's medians (sorted sample),
// chroma and brightness images, their bins, the table lookup, vertical box blur and the ridge.
void StraightforwardFieldMap(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const Frame frame = BenchFrame(width, height);
  const config::LearnedModel& m = FieldModel();
  const config::SoilNormalisedTable& t = m.soil_table();
  const int nb = static_cast<int>(t.chroma_bins()), nl = static_cast<int>(t.brightness_bins());
  std::vector<float> table(static_cast<size_t>(nl) * nb * nb, 0.5f);
  for (int i = 0; i < t.cell_size(); ++i) {
    const double w = t.evidence(i) / (t.evidence(i) + t.abstain_evidence());
    table[t.cell(i)] = static_cast<float>(1 / (1 + std::exp(-w * t.logit(i))));
  }
  const float chroma_scale = static_cast<float>(nb / (2 * t.chroma_range()));
  const float l_scale = static_cast<float>(nl / (t.brightness_max() - t.brightness_min()));
  cv::Mat rgb, binned, f, logs, ch[3], a, b, l, colour, vertical, left, right, ridge, map;
  auto median = [](const cv::Mat& x) {
    std::vector<float> v;
    for (int y = 4; y < x.rows; y += 8)
      for (int c = 4; c < x.cols; c += 8) v.push_back(x.at<float>(y, c));
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  for (auto _ : state) {
    cv::cvtColor(frame.raw, rgb, cv::COLOR_BayerBG2RGB);
    cv::resize(rgb, binned, cv::Size(width / 2, height / 2), 0, 0, cv::INTER_AREA);
    binned.convertTo(f, CV_32F, 1 / 255.0);
    cv::max(f, 0.5 / 255, f);
    cv::log(f, logs);
    cv::split(logs, ch);
    a = ch[1] - ch[0];
    b = ch[1] - ch[2];
    l = (ch[0] + ch[1] + ch[2]) / 3;
    a -= median(a);
    b -= median(b);
    l -= median(l);
    colour.create(a.size(), CV_32F);
    for (int y = 0; y < a.rows; ++y)
      for (int x = 0; x < a.cols; ++x) {
        auto bin = [](float v, int n) { return std::clamp(static_cast<int>(std::floor(v)), 0, n - 1); };
        const int ia = bin((a.at<float>(y, x) + static_cast<float>(t.chroma_range())) * chroma_scale, nb);
        const int ib = bin((b.at<float>(y, x) + static_cast<float>(t.chroma_range())) * chroma_scale, nb);
        const int il = bin((l.at<float>(y, x) - static_cast<float>(t.brightness_min())) * l_scale, nl);
        colour.at<float>(y, x) = 255 * table[(static_cast<size_t>(il) * nb + ia) * nb + ib];
      }
    cv::blur(colour, vertical, cv::Size(1, static_cast<int>(m.ridge_length_px())));
    const int d = static_cast<int>(m.ridge_half_width_px());
    const cv::Mat shift_left = (cv::Mat_<float>(2, 3) << 1, 0, d, 0, 1, 0);
    const cv::Mat shift_right = (cv::Mat_<float>(2, 3) << 1, 0, -d, 0, 1, 0);
    cv::warpAffine(vertical, left, shift_left, vertical.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    cv::warpAffine(vertical, right, shift_right, vertical.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    ridge = cv::max(vertical - (left + right) * 0.5, 0);
    cv::Mat level = vertical * m.colour_weight() + ridge * m.ridge_weight();
    level.convertTo(map, CV_8U);
    benchmark::DoNotOptimize(map.data);
  }
}

// The two halves of the fused chain, to see where the time goes.
void MapOnly(benchmark::State& state, config::MapMethod method) {
  const Frame frame = BenchFrame(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const config::LearnedModel model = BenchModel();
  ProbabilityMapper mapper(method, config::MapOptions(), &model);
  cv::Mat map;
  for (auto _ : state) {
    mapper.Compute(frame, map);
    benchmark::DoNotOptimize(map.data);
  }
}

void WarpOnly(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const auto warp = GroundWarp::Build(BenchCalibration(width, height), BenchRegion(), kMapBinning);
  cv::Mat storage(height / 2 + 1, width / 2, CV_8UC1, cv::Scalar(100)), tile;
  const cv::Mat map = storage.rowRange(0, height / 2);  // padded like CameraPipeline's
  for (auto _ : state) {
    warp->Apply(map, tile);
    benchmark::DoNotOptimize(tile.data);
  }
}

void WarpBuild(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const CameraCalibration c = BenchCalibration(width, height);
  for (auto _ : state) benchmark::DoNotOptimize(GroundWarp::Build(c, BenchRegion(), kMapBinning));
}

#define SIZES Args({2048, 1536})->Args({1280, 1024})->Unit(benchmark::kMillisecond)
// One frame of the node's loop at 55 Hz: each iteration waits (untimed) for its trigger slot, then
// times what the frame thread does: queue the frame for the recording (when recording) and
// turn it into a tile. The recorder's writing thread serializes, compresses and writes to a file
// in /tmp meanwhile (at nice 10); frames it could not take are counted. Eight frames of different
// noise in turn, as a camera's frames differ, so compression finds no copy of the last frame.
void FramePath(benchmark::State& state, std::optional<recording::mcap::Compression> compression) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  std::vector<Frame> frames;
  for (uint32_t seed = 0; seed < 8; ++seed) frames.push_back(BenchFrame(width, height, seed));
  CameraPipeline pipeline(ProbabilityMapper(config::LEARNED, config::MapOptions(), &FieldModel()),
                          GroundWarp::Build(BenchCalibration(width, height), BenchRegion(), kMapBinning));
  const std::string path = "/tmp/camera_bench_frames_" + std::to_string(getpid()) + ".mcap";
  std::unique_ptr<FrameRecorder> recorder;
  if (compression) {
    FrameRecorderOptions options;
    options.compression = *compression;
    recorder = std::make_unique<FrameRecorder>("cam0", options, path);
  }
  GroundTile tile;
  const auto period = std::chrono::nanoseconds(18'181'818);
  auto slot = std::chrono::steady_clock::now();
  int64_t n = 0;
  double record_s = 0;  // in Record alone
  for (auto _ : state) {
    std::this_thread::sleep_until(slot += period);
    const auto start = std::chrono::steady_clock::now();
    Frame& frame = frames[static_cast<size_t>(n % 8)];
    frame.trigger_stamp_ns = ++n * period.count();
    if (recorder) {
      recorder->Record(frame);
      record_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    pipeline.Process(frame, &tile);
    benchmark::DoNotOptimize(tile.probability.data);
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  if (recorder) {
    recorder->Stop();
    const FrameRecordingStats stats = recorder->Stats();
    state.counters["recorded"] = static_cast<double>(stats.recorded);
    state.counters["dropped"] = static_cast<double>(stats.dropped);
    state.counters["MB"] = static_cast<double>(stats.bytes_written) / 1e6;
    state.counters["record_us"] = 1e6 * record_s / static_cast<double>(n);
    std::remove(path.c_str());
  }
}

#define RIG_RATE Args({640, 480})->Args({2048, 1536})->UseManualTime()->Iterations(165)->Unit(benchmark::kMillisecond)
BENCHMARK_CAPTURE(FramePath, no_recording, std::nullopt)->RIG_RATE;
BENCHMARK_CAPTURE(FramePath, recording_none, recording::mcap::Compression::kNone)->RIG_RATE;
BENCHMARK_CAPTURE(FramePath, recording_lz4, recording::mcap::Compression::kLz4)->RIG_RATE;
BENCHMARK_CAPTURE(FramePath, recording_zstd, recording::mcap::Compression::kZstd)->RIG_RATE;

BENCHMARK_CAPTURE(FrameToTile, chroma, config::CHROMA)->SIZES;
BENCHMARK_CAPTURE(FrameToTile, learned, config::LEARNED)->SIZES;
BENCHMARK_CAPTURE(FrameToTile, learned_field, config::LEARNED, true)->SIZES;
BENCHMARK_CAPTURE(FrameToTile, green_pca, config::GREEN_PCA)->SIZES;
BENCHMARK_CAPTURE(FrameToTile, paper_pca, config::PAPER_PCA)->SIZES;
BENCHMARK(StraightforwardChain)->SIZES;
BENCHMARK_CAPTURE(MapOnly, chroma, config::CHROMA)->SIZES;
BENCHMARK_CAPTURE(MapOnly, learned, config::LEARNED)->SIZES;
BENCHMARK_CAPTURE(MapOnly, green_pca, config::GREEN_PCA)->SIZES;
BENCHMARK(FieldMap)->SIZES;
BENCHMARK(StraightforwardFieldMap)->SIZES;
BENCHMARK(WarpOnly)->SIZES;
BENCHMARK(WarpBuild)->SIZES;

}  // namespace
}  // namespace asparagus::camera

int main(int argc, char** argv) {
  cv::setNumThreads(0);  // one core: OpenCV's own threads off
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
