#include "sim/render.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>

#include "sim/sequence.h"
#include "sim/test/test_util.h"

namespace asparagus::sim {
namespace {

SimOptions Small(const std::string& preset, int width, int height, config::PixelFormat format) {
  SimOptions o = PresetOptions(preset);
  o.rig.width_px = width;
  o.rig.height_px = height;
  o.rig.pixel_format = format;
  o.num_frames = 60;
  return o;
}

TEST(Render, SameSeedGivesBitIdenticalImagesWhateverTheThreads) {
  SimOptions o = Small("farm", 320, 240, config::BAYER_RG8);
  o.render.labels = true;
  const Simulation sim = MakeSimulation(o);
  const Renderer one(sim.scene, sim.rig, o.render);
  o.render.threads = 2;
  const Simulation sim2 = MakeSimulation(o);
  const Renderer two(sim2.scene, sim2.rig, o.render);
  for (int c = 0; c < 3; ++c) {
    const CameraImage a = one.Render(sim.frames[20], c), b = two.Render(sim2.frames[20], c);
    EXPECT_EQ(testing::ImageHash(a.raw), testing::ImageHash(b.raw)) << "camera " << c;
    EXPECT_EQ(testing::ImageHash(a.labels), testing::ImageHash(b.labels)) << "camera " << c;
  }
  o.seed = 2;
  o.render.noise_seed = 2;
  const Simulation other = MakeSimulation(o);
  const Renderer three(other.scene, other.rig, o.render);
  EXPECT_NE(testing::ImageHash(one.Render(sim.frames[20], 0).raw), testing::ImageHash(three.Render(other.frames[20], 0).raw));
}

TEST(Render, PixelFormatsAndTheRggbMosaic) {
  SimOptions o = Small("lab", 64, 48, config::RGB8);
  o.render.sensor.noise = false;
  o.render.sensor.exposure_jitter = 0;
  const Simulation rgb_sim = MakeSimulation(o);
  const cv::Mat rgb = Renderer(rgb_sim.scene, rgb_sim.rig, o.render).Render(rgb_sim.frames[0], 0).raw;
  o.rig.pixel_format = config::BAYER_RG8;
  const Simulation bayer_sim = MakeSimulation(o);
  const cv::Mat bayer = Renderer(bayer_sim.scene, bayer_sim.rig, o.render).Render(bayer_sim.frames[0], 0).raw;
  o.rig.pixel_format = config::MONO8;
  const Simulation mono_sim = MakeSimulation(o);
  const cv::Mat mono = Renderer(mono_sim.scene, mono_sim.rig, o.render).Render(mono_sim.frames[0], 0).raw;
  ASSERT_EQ(rgb.type(), CV_8UC3);
  ASSERT_EQ(bayer.type(), CV_8UC1);
  ASSERT_EQ(mono.type(), CV_8UC1);
  EXPECT_EQ(rgb.size(), cv::Size(64, 48));
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) {
      const int c = v % 2 == 0 ? (u % 2 == 0 ? 0 : 1) : (u % 2 == 0 ? 1 : 2);
      ASSERT_EQ(bayer.at<uint8_t>(v, u), rgb.at<cv::Vec3b>(v, u)[c]) << u << "," << v;
      const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);
      ASSERT_NEAR(mono.at<uint8_t>(v, u), 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2], 1.5);
    }
  }
}

TEST(Render, DroppedFrameIsEmpty) {
  SimOptions o = Small("lab", 64, 48, config::MONO8);
  o.motion.drops.push_back({1, 3});
  const Simulation sim = MakeSimulation(o);
  const Renderer r(sim.scene, sim.rig, o.render);
  EXPECT_TRUE(r.Render(sim.frames[3], 1).raw.empty());
  EXPECT_FALSE(r.Render(sim.frames[3], 0).raw.empty());
}

// Spears are a few percent of the pixels, and the colour variance of an image is dominated by
// soil and light, not by the spear/soil difference.
TEST(Render, SpearsAreAFewPercentAndDoNotDominateTheColourVariance) {
  SimOptions o = Small("farm", 320, 240, config::RGB8);
  o.render.labels = true;
  o.num_frames = 56;
  const Simulation sim = MakeSimulation(o);
  const Renderer r(sim.scene, sim.rig, o.render);
  double spear_px = 0, total_px = 0, between = 0, total_var = 0;
  for (int f : {0, 25, 50}) {
    for (int c = 0; c < 3; ++c) {
      const CameraImage im = r.Render(sim.frames[f], c);
      double n[2] = {0, 0}, sum[2][3] = {}, sum_all[3] = {}, sq_all[3] = {};
      for (int v = 0; v < im.raw.rows; ++v) {
        for (int u = 0; u < im.raw.cols; ++u) {
          const uint16_t id = im.labels.at<uint16_t>(v, u);
          const ObjectKind kind = id ? sim.scene.objects[id - 1].kind : ObjectKind::kWeed;
          const bool spear = id && kind != ObjectKind::kWeed && kind != ObjectKind::kFernStalk;
          const cv::Vec3b p = im.raw.at<cv::Vec3b>(v, u);
          n[spear] += 1;
          for (int k = 0; k < 3; ++k) {
            sum[spear][k] += p[k];
            sum_all[k] += p[k];
            sq_all[k] += p[k] * p[k];
          }
        }
      }
      const double N = n[0] + n[1];
      spear_px += n[1];
      total_px += N;
      for (int k = 0; k < 3; ++k) {
        const double mean = sum_all[k] / N;
        total_var += sq_all[k] / N - mean * mean;
        for (int cls = 0; cls < 2; ++cls) {
          if (n[cls] > 0) between += n[cls] / N * std::pow(sum[cls][k] / n[cls] - mean, 2);
        }
      }
    }
  }
  const double fraction = spear_px / total_px;
  EXPECT_GT(fraction, 0.005);
  EXPECT_LT(fraction, 0.08);
  // Share of the variance explained by spear vs not-spear.
  EXPECT_LT(between / total_var, 0.1) << "spear fraction " << fraction;
  RecordProperty("spear_fraction", std::to_string(fraction));
  RecordProperty("spear_variance_share", std::to_string(between / total_var));
}

TEST(Render, RejectsBadOptions) {
  SimOptions o = Small("lab", 64, 48, config::MONO8);
  const Simulation sim = MakeSimulation(o);
  RenderOptions bad;
  bad.aa_per_axis = 0;
  EXPECT_THROW(Renderer(sim.scene, sim.rig, bad), std::invalid_argument);
}

// An unlit grey ground of reflectance 0.5 without noise gives DN 127.5; a camera that delivers
// sRGB gives 255 (1.055 * 0.5^(1 / 2.4) - 0.055) = 187.5 (IEC 61966-2-1).
TEST(Render, SrgbEncodingFollowsTheStandardCurve) {
  SimOptions o = Small("lab", 32, 24, config::RGB8);
  o.render.plain_ground_rgb = std::array<float, 3>{0.5f, 0.5f, 0.5f};
  o.render.lighting.unlit = true;
  o.render.sensor.noise = false;
  o.scene.spacing_m = 1000;  // no spears
  o.render.sensor.encoding = SensorOptions::Encoding::kSrgb;
  const Simulation sim = MakeSimulation(o);
  const cv::Mat raw = Renderer(sim.scene, sim.rig, o.render).Render(sim.frames[0], 0).raw;
  const cv::Vec3b p = raw.at<cv::Vec3b>(12, 16);
  EXPECT_NEAR(p[0], 187.5, 0.6);
  EXPECT_EQ(p[0], p[2]);
  EXPECT_EQ(sim.rig.camera(0).encoding(), config::SRGB);  // the dataset's rig says so
  EXPECT_NEAR(SrgbEncode(0.002), 0.02584, 1e-6);        // the linear toe
}

TEST(Render, JpegNeedsRgbAndChangesTheImage) {
  SimOptions o = Small("field_jpeg", 160, 120, config::RGB8);
  const Simulation sim = MakeSimulation(o);
  const cv::Mat jpeg = Renderer(sim.scene, sim.rig, o.render).Render(sim.frames[0], 0).raw;
  o.render.sensor.jpeg_quality = 0;
  const cv::Mat plain = Renderer(sim.scene, sim.rig, o.render).Render(sim.frames[0], 0).raw;
  ASSERT_EQ(jpeg.type(), CV_8UC3);
  const double rms = cv::norm(jpeg, plain, cv::NORM_L2) / std::sqrt(static_cast<double>(plain.total() * 3));
  EXPECT_GT(rms, 0.5);  // compressed at quality 70
  EXPECT_LT(rms, 8.0);  // but the same picture
  o.render.sensor.jpeg_quality = 70;
  o.rig.pixel_format = config::BAYER_RG8;
  const Simulation bayer = MakeSimulation(o);
  EXPECT_THROW(Renderer(bayer.scene, bayer.rig, o.render), std::invalid_argument);
}

TEST(ColourTemperature, WarmIsRedderThanCold) {
  const auto warm = ColourTemperature(3000), cold = ColourTemperature(8000);
  EXPECT_GT(warm[0] / warm[2], cold[0] / cold[2]);
  EXPECT_NEAR(0.2126 * warm[0] + 0.7152 * warm[1] + 0.0722 * warm[2], 1, 1e-12);
}

}  // namespace
}  // namespace asparagus::sim
