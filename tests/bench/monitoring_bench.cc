// The bridge's per-sample work on the largest sample of the main job, a 1.15 MB ground tile
// (1200 x 960, 75 % zeros): checking that it decodes (DecodesAsTopic, the generated deserializer),
// framing it for one viewer (MessageDataFrame) and queueing it (SendQueue), beside the
// straightforward copy of its bytes into a string that any forwarding costs.
//   monitoring_bench [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>

#include <random>

#include "monitoring/decode.h"
#include "monitoring/foxglove_protocol.h"
#include "monitoring/send_queue.h"

namespace asparagus::monitoring {
namespace {

std::vector<uint8_t> TileBytes() {
  asparagus_msgs::msg::GroundTile tile;
  tile.camera_id("cam0");
  tile.region().width_px(1200);
  tile.region().height_px(960);
  std::vector<uint8_t> data(1200 * 960, 0);
  std::mt19937 random(1);
  for (size_t i = 0; i < data.size(); i += 4) data[i] = static_cast<uint8_t>(random());
  tile.data(std::move(data));
  asparagus_msgs::msg::GroundTilePubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&tile)());
  type.serialize(&tile, &payload);
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

const std::vector<uint8_t>& Tile() {
  static const std::vector<uint8_t> bytes = TileBytes();
  return bytes;
}

void BM_CopyTile(benchmark::State& state) {
  for (auto _ : state) {
    std::string copy(reinterpret_cast<const char*>(Tile().data()), Tile().size());
    benchmark::DoNotOptimize(copy.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * Tile().size()));
}
BENCHMARK(BM_CopyTile);

void BM_DecodeCheckTile(benchmark::State& state) {
  std::string error;
  for (auto _ : state) benchmark::DoNotOptimize(DecodesAsTopic("rt/asparagus/ground_tiles", Tile(), &error));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * Tile().size()));
}
BENCHMARK(BM_DecodeCheckTile);

void BM_FrameAndQueueTile(benchmark::State& state) {
  SendQueue queue(16'000'000);
  for (auto _ : state) {
    queue.Push({std::make_shared<const std::string>(MessageDataFrame(1, 0, Tile().data(), Tile().size())), true, true});
    if (queue.size() > 8) queue.Pop();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * Tile().size()));
}
BENCHMARK(BM_FrameAndQueueTile);

}  // namespace
}  // namespace asparagus::monitoring

BENCHMARK_MAIN();
