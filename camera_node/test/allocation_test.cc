// The frame path of camera_node allocates nothing in the steady state (issue 36 item 2): a
// counting allocator (this executable's malloc family, before glibc's) counts the heap
// allocations the measuring thread makes once the buffers have the camera's sizes: in
// CameraPipeline::Process with the deployed map (LEARNED, the shipped field model) and every map
// method, and in the tile's conversion to its message. (Fast DDS's write is not: over shared
// memory it allocates once per DATA_FRAG, in SharedMemTransport::copy_to_shared_buffer.) Its own executable: the interposed malloc
// serves the whole process; other threads (Fast DDS's) are not counted.
#include <gtest/gtest.h>

#include <cstddef>

#include "camera_node/camera_pipeline.h"
#include "camera_node/test/test_scene.h"
#include "common/config.h"
#include "common/contract_msgs.h"

extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* p, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
}

namespace {
// Counted on the measuring thread only, from when it sets `counting`.
thread_local bool counting = false;
thread_local uint64_t counted = 0;
void Count() {
  if (counting) ++counted;
}
}  // namespace

extern "C" {
void* malloc(size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, size_t size) {
  Count();
  return __libc_realloc(p, size);
}
void* memalign(size_t alignment, size_t size) {
  Count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) { return memalign(alignment, size); }
int posix_memalign(void** out, size_t alignment, size_t size) {
  *out = memalign(alignment, size);
  return *out ? 0 : 12;  // ENOMEM
}
}

namespace asparagus::camera {
namespace {

Frame SoilFrame(int index) {
  Frame f;
  f.camera_id = "cam0";
  f.frame_index = index;
  f.trigger_stamp_ns = 1'000'000'000 + index * 18'181'818LL;
  f.pixel_format = config::BAYER_RG8;
  f.raw.create(480, 640, CV_8UC1);
  for (int y = 0; y < f.raw.rows; ++y)
    for (int x = 0; x < f.raw.cols; ++x) f.raw.at<uint8_t>(y, x) = static_cast<uint8_t>(70 + (x * 7 + y * 13 + index) % 90);
  return f;
}

// Heap allocations of `frames` frames through `pipeline` into one reused tile, after two frames
// that size its buffers.
uint64_t SteadyAllocations(CameraPipeline& pipeline, int frames) {
  GroundTile tile;
  std::vector<Frame> input;
  for (int i = 0; i < frames + 2; ++i) input.push_back(SoilFrame(i));
  pipeline.Process(input[0], &tile);
  pipeline.Process(input[1], &tile);
  counted = 0;
  counting = true;
  for (int i = 2; i < frames + 2; ++i) pipeline.Process(input[i], &tile);
  counting = false;
  return counted;
}

CameraPipeline Pipeline(config::MapMethod method, const config::LearnedModel* model) {
  return CameraPipeline(ProbabilityMapper(method, config::MapOptions(), model),
                        GroundWarp::Build(testing::TestCalibration(), testing::TestRegion(), kMapBinning));
}

TEST(SteadyStateAllocationTest, TheDeployedFramePathAllocatesNothing) {
  const auto model = LoadConfig<config::LearnedModel>(MODEL_DIR "/learned_field.pbtxt");
  CameraPipeline pipeline = Pipeline(config::LEARNED, &model);
  EXPECT_EQ(SteadyAllocations(pipeline, 20), 0u);
}

TEST(SteadyStateAllocationTest, EveryMapMethodAllocatesNothing) {
  for (const auto method : {config::CHROMA, config::GREEN_PCA, config::PAPER_PCA}) {
    CameraPipeline pipeline = Pipeline(method, nullptr);
    EXPECT_EQ(SteadyAllocations(pipeline, 20), 0u) << config::MapMethod_Name(method);
  }
}

// The counter counts: a fresh tile per frame allocates its probability image every frame.
TEST(SteadyStateAllocationTest, AFreshTilePerFrameIsCounted) {
  CameraPipeline pipeline = Pipeline(config::CHROMA, nullptr);
  const Frame frame = SoilFrame(0);
  GroundTile warm;
  pipeline.Process(frame, &warm);
  counted = 0;
  counting = true;
  for (int i = 0; i < 5; ++i) {
    GroundTile fresh;
    pipeline.Process(frame, &fresh);
  }
  counting = false;
  EXPECT_GE(counted, 5u);
}

// The tile's message, reused, is filled without allocating; a new message per frame allocates.
TEST(SteadyStateAllocationTest, TheTileMessageIsFilledWithoutAllocating) {
  CameraPipeline pipeline = Pipeline(config::CHROMA, nullptr);
  GroundTile tile;
  pipeline.Process(SoilFrame(0), &tile);
  asparagus_msgs::msg::GroundTile msg;
  ToMsg(tile, &msg);
  counted = 0;
  counting = true;
  for (int i = 0; i < 10; ++i) ToMsg(tile, &msg);
  const uint64_t reused = counted;
  counted = 0;
  for (int i = 0; i < 10; ++i) {
    const asparagus_msgs::msg::GroundTile fresh = ToMsg(tile);
    EXPECT_EQ(fresh.data().size(), tile.probability.total());
  }
  counting = false;
  EXPECT_EQ(reused, 0u);
  EXPECT_GE(counted, 10u);
}

}  // namespace
}  // namespace asparagus::camera

