// What the recorder's writing sustains (issue 33): one second of the main job at full rate (3
// cameras at 55 Hz: their ground tiles, rendered by the simulator and mapped by camera_node's
// pipeline, plus hypotheses, tracks and odometry of each instant) written to a file in /tmp, per
// iteration, by
//   - Writer/{none,lz4,zstd}: our MCAP writer (chunks of 4 MB, CRCs, indexes, summary);
//   - Recorder/{lz4,zstd}: the recorder's whole path (Offer from another thread, queue, writer);
//   - PlainFwrite: the straightforward implementation, every record fwrite'n as it comes (no
//     chunks, no compression, no CRC, no index).
// bytes_per_second is of the messages' bytes; realtime_x how many seconds of data one second of
// writing takes care of (>= 1 keeps up). The files land in the page cache: a slower disk bounds
// the figures from below.
//
//   recording_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <memory>

#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/msg_conversions.h"
#include "common/topics.h"
#include "harness/sim_run.h"
#include "recording/file_io.h"
#include "recording/mcap.h"
#include "recording/recorder.h"
#include "tests/recording/sample_messages.h"

namespace asparagus::recording {
namespace {

constexpr int kInstantsPerSecond = 55;

using asparagus::testing::Serialize;

struct Sample {
  int topic;
  std::vector<uint8_t> bytes;
};

// One second at full rate: the simulator's lab bed, 3 cameras; the rendered instants repeat.
const std::vector<Sample>& OneSecond() {
  static const std::vector<Sample> samples = [] {
    static const auto model = LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt");
    harness::SimRunOptions o;
    o.preset = "lab";
    o.width_px = 2048;
    o.height_px = 1536;
    o.num_frames = 4;
    o.model = &model;
    const harness::SimRun run = harness::RunSimulation(o);
    std::vector<std::vector<Sample>> instants;
    for (const auto& tiles : run.tiles) {
      std::vector<Sample>& instant = instants.emplace_back();
      for (const GroundTile& t : tiles) {
        const asparagus_msgs::msg::GroundTile m = ToMsg(t);
        instant.push_back({0, Serialize<topics::GroundTiles>(m)});
      }
      asparagus_msgs::msg::HypothesisArray h;
      h.hypotheses().resize(6);
      instant.push_back({1, Serialize<topics::Hypotheses>(h)});
      asparagus_msgs::msg::TrackArray tr;
      tr.tracks().resize(10);
      instant.push_back({2, Serialize<topics::Tracks>(tr)});
      instant.push_back({3, Serialize<topics::Odometry>(geometry_msgs::msg::TwistWithCovarianceStamped())});
    }
    std::vector<Sample> all;
    for (int k = 0; k < kInstantsPerSecond; ++k) {
      for (const Sample& s : instants[static_cast<size_t>(k) % instants.size()]) all.push_back(s);
    }
    return all;
  }();
  return samples;
}

uint64_t Bytes(const std::vector<Sample>& samples) {
  uint64_t n = 0;
  for (const Sample& s : samples) n += s.bytes.size();
  return n;
}

std::string BenchFile() { return "/tmp/recording_bench_" + std::to_string(getpid()) + ".mcap"; }

void Report(benchmark::State& state, const std::vector<Sample>& second) {
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * Bytes(second)));
  state.counters["realtime_x"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["tile_kB"] = static_cast<double>(second[0].bytes.size()) / 1e3;
}

void Writer(benchmark::State& state, mcap::Compression compression) {
  const std::vector<Sample>& second = OneSecond();
  const std::string path = BenchFile();
  uint64_t file_bytes = 0;
  for (auto _ : state) {
    FileSink sink(path);
    mcap::WriterOptions options;
    options.compression = compression;
    mcap::Writer w(sink, options);
    for (int c = 0; c < 4; ++c) w.AddChannel(0, "rt/" + std::to_string(c), "cdr", {});
    uint64_t t = 0;
    for (const Sample& s : second) {
      w.Write(mcap::Message{static_cast<uint16_t>(s.topic + 1), 0, ++t, t, s.bytes.data(), s.bytes.size()});
    }
    w.Close();
    file_bytes = w.committed_bytes();
  }
  ::unlink(path.c_str());
  Report(state, second);
  state.counters["file_MB"] = static_cast<double>(file_bytes) / 1e6;
}

void RecorderPath(benchmark::State& state, mcap::Compression compression) {
  const std::vector<Sample>& second = OneSecond();
  const std::string path = BenchFile();
  for (auto _ : state) {
    RecorderOptions options;
    options.writer.compression = compression;
    Recorder recorder(options, [&](int) { return std::make_unique<FileSink>(path); });
    for (int c = 0; c < 4; ++c) {
      TopicToRecord t;
      t.topic = "rt/" + std::to_string(c);
      recorder.AddTopic(t);
    }
    int64_t time = 0;
    for (const Sample& s : second) {
      RecordedSample r;
      r.topic = s.topic;
      r.writer_sequence = static_cast<uint64_t>(++time);
      r.log_time_ns = time;
      r.bytes = s.bytes;  // the copy the DDS callback makes
      recorder.Offer(std::move(r));
    }
    recorder.Stop();
    if (recorder.Stats().topics[0].dropped != 0) state.SkipWithError("the recorder dropped samples");
  }
  ::unlink(path.c_str());
  Report(state, second);
}

// Records as they come, through stdio's buffer: what a first implementation would do.
void PlainFwrite(benchmark::State& state) {
  const std::vector<Sample>& second = OneSecond();
  const std::string path = BenchFile();
  for (auto _ : state) {
    FILE* f = std::fopen(path.c_str(), "wb");
    uint64_t t = 0;
    for (const Sample& s : second) {
      const uint8_t op = 0x05;
      const uint64_t length = 22 + s.bytes.size();
      const uint16_t channel = static_cast<uint16_t>(s.topic + 1);
      const uint32_t sequence = 0;
      ++t;
      std::fwrite(&op, 1, 1, f);
      std::fwrite(&length, 8, 1, f);
      std::fwrite(&channel, 2, 1, f);
      std::fwrite(&sequence, 4, 1, f);
      std::fwrite(&t, 8, 1, f);
      std::fwrite(&t, 8, 1, f);
      std::fwrite(s.bytes.data(), 1, s.bytes.size(), f);
    }
    std::fclose(f);
  }
  ::unlink(path.c_str());
  Report(state, second);
}

BENCHMARK_CAPTURE(Writer, none, mcap::Compression::kNone)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(Writer, lz4, mcap::Compression::kLz4)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(Writer, zstd, mcap::Compression::kZstd)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(RecorderPath, lz4, mcap::Compression::kLz4)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(RecorderPath, zstd, mcap::Compression::kZstd)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(PlainFwrite)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace asparagus::recording

BENCHMARK_MAIN();
