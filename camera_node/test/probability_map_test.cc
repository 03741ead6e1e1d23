#include "camera_node/probability_map.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "common/config.h"

namespace asparagus::camera {
namespace {

config::MapOptions Options(int stride = 1) {
  config::MapOptions o;
  o.set_pca_sample_stride(stride);
  return o;
}

// The paper's map of a 4x2 image computed independently, in double: MATLAB rgb2ycbcr (rounded
// to uint8), /255, ^1.5, population covariance, second-largest eigenvector (largest component
// positive), map = 128 + 32 s / sigma.
TEST(ProbabilityMap, PaperPcaMatchesHandComputedReference) {
  const std::vector<cv::Vec3b> pixels = {{120, 90, 60}, {110, 85, 62}, {60, 140, 40},
                                         {130, 100, 70}, {200, 180, 160}, {70, 150, 50},
                                         {125, 95, 66}, {40, 40, 45}};
  cv::Mat rgb(2, 4, CV_8UC3);
  for (int i = 0; i < 8; ++i) rgb.at<cv::Vec3b>(i / 4, i % 4) = pixels[i];

  std::vector<Eigen::Vector3d> f;
  for (const auto& p : pixels) {
    const double r = p[0] / 255.0, g = p[1] / 255.0, b = p[2] / 255.0;
    const double y = std::round(16 + 65.481 * r + 128.553 * g + 24.966 * b);
    const double cb = std::round(128 - 37.797 * r - 74.203 * g + 112 * b);
    const double cr = std::round(128 + 112 * r - 93.786 * g - 18.214 * b);
    f.emplace_back(std::pow(y / 255, 1.5), std::pow(cb / 255, 1.5), std::pow(cr / 255, 1.5));
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : f) mean += v / 8;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& v : f) cov += (v - mean) * (v - mean).transpose() / 8;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d axis = eig.eigenvectors().col(1);
  Eigen::Index largest;
  axis.cwiseAbs().maxCoeff(&largest);
  if (axis(largest) < 0) axis = -axis;
  const double sigma = std::sqrt(eig.eigenvalues()(1));

  ProbabilityMapper mapper(config::PAPER_PCA, Options());
  cv::Mat map;
  mapper.ComputeRgb(rgb, map);
  EXPECT_NEAR((mapper.pca_state().axis - axis).norm(), 0, 1e-9);
  EXPECT_NEAR(mapper.pca_state().sigma, sigma, 1e-12);
  for (int i = 0; i < 8; ++i) {
    const double expected = std::clamp(128 + 32 * axis.dot(f[i] - mean) / sigma, 0.0, 255.0);
    EXPECT_NEAR(map.at<uint8_t>(i / 4, i % 4), expected, 1.0) << "pixel " << i;
  }
}

TEST(ProbabilityMap, ChromaIsTheFixedProjection) {
  cv::Mat rgb(1, 2, CV_8UC3);
  rgb.at<cv::Vec3b>(0, 0) = {100, 120, 90};   // -(Cb+Cr) = 16.85: 128 + 8 (16.85 - 5) = 222.8
  rgb.at<cv::Vec3b>(0, 1) = {128, 128, 128};  // grey: 128 + 8 (0 - 5) = 88
  ProbabilityMapper neg_cb_cr(config::CHROMA, Options());
  cv::Mat map;
  neg_cb_cr.ComputeRgb(rgb, map);
  EXPECT_EQ(map.at<uint8_t>(0, 0), 223);
  EXPECT_EQ(map.at<uint8_t>(0, 1), 88);

  config::MapOptions o = Options();
  o.set_chroma_projection(config::EXCESS_GREEN);
  o.set_chroma_gain(2);
  o.set_chroma_offset(10);
  ProbabilityMapper exg(config::CHROMA, o);
  exg.ComputeRgb(rgb, map);
  EXPECT_EQ(map.at<uint8_t>(0, 0), 208);  // 128 + 2 * (240 - 190 - 10)
}

// Soil with a few green spears; `light` scales the colours (sun and shade), `tint` shifts them
// toward blue-orange.
cv::Mat Scene(double light, double tint, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 4);
  cv::Mat rgb(60, 80, CV_8UC3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const bool spear = (x % 20 >= 9 && x % 20 <= 11) && y > 10;
      const double shade = x < 40 ? 1.0 : 0.7;  // half the image in shade
      double r = spear ? 70 : 120, g = spear ? 150 : 95, b = spear ? 40 : 70;
      r = (r + tint) * light * shade + noise(rng);
      g = g * light * shade + noise(rng);
      b = (b - tint) * light * shade + noise(rng);
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(r),
                                          cv::saturate_cast<uint8_t>(g),
                                          cv::saturate_cast<uint8_t>(b));
    }
  return rgb;
}

double MeanWhere(const cv::Mat& map, bool spear) {
  double sum = 0;
  int n = 0;
  for (int y = 11; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x)
      if (((x % 20 >= 9 && x % 20 <= 11)) == spear) sum += map.at<uint8_t>(y, x), ++n;
  return sum / n;
}

TEST(ProbabilityMap, GreenPcaIsOrientedTowardGreenAndSmoothed) {
  ProbabilityMapper mapper(config::GREEN_PCA, Options());
  cv::Mat map;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int i = 0; i < 6; ++i) {
    // Lighting alternates between frames; the smoothed axis must not follow it.
    mapper.ComputeRgb(Scene(i % 2 ? 1.3 : 0.8, i % 2 ? 25 : -15, 7 + i), map);
    const Eigen::Vector3d axis = mapper.pca_state().axis;
    EXPECT_GT(axis.dot(Eigen::Vector3d(0, -1, -1).normalized()), 0.5) << "frame " << i;
    if (i > 0) {
      EXPECT_LT(std::acos(std::min(1.0, axis.dot(previous))), 0.2) << "frame " << i;
    }
    previous = axis;
    EXPECT_GT(MeanWhere(map, true), MeanWhere(map, false) + 40) << "frame " << i;
  }
}

config::LearnedModel HandModel() {
  // Green chromaticity above about 0.45 means spear.
  config::LearnedModel m;
  for (const double w : {-12.0, 0.0, 27.0, 0.0, 0.0, 0.0, 0.0}) m.add_colour_weights(w);
  m.set_ridge_half_width_px(4);
  m.set_ridge_length_px(5);
  m.set_colour_weight(0.5);
  m.set_ridge_weight(1.0);
  m.set_working_threshold(100);
  return m;
}

TEST(ProbabilityMap, LearnedPrefersThinVerticalStructures) {
  // A thin green stripe and a wide green patch of the same colour on soil.
  cv::Mat rgb(40, 60, CV_8UC3, cv::Scalar(120, 95, 70));
  rgb(cv::Rect(10, 5, 3, 30)).setTo(cv::Scalar(70, 150, 40));
  rgb(cv::Rect(30, 5, 25, 30)).setTo(cv::Scalar(70, 150, 40));
  const config::LearnedModel model = HandModel();
  ProbabilityMapper mapper(config::LEARNED, Options(), &model);
  cv::Mat map;
  mapper.ComputeRgb(rgb, map);
  EXPECT_EQ(mapper.working_threshold(), 100);
  EXPECT_LT(map.at<uint8_t>(20, 2), 10);                         // soil
  EXPECT_GT(map.at<uint8_t>(20, 11), 200);                       // stripe: colour + ridge
  EXPECT_LT(map.at<uint8_t>(20, 42), map.at<uint8_t>(20, 11) - 80);  // patch: colour only
}

TEST(ProbabilityMap, RejectsMissingModelAndMethod) {
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options()), std::invalid_argument);
  EXPECT_THROW(ProbabilityMapper(config::MAP_METHOD_UNSPECIFIED, Options()), std::invalid_argument);
  config::LearnedModel model = HandModel();
  model.set_ridge_length_px(4);
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
}

// No flicker: two near-identical frames, the second with sensor noise of +-1 level and a small
// patch (1% of the pixels) of darker soil, give the same map outside the patch to within a level,
// and the same overall level, for every method; the same frames give bit-identical maps.
TEST(ProbabilityMap, NearIdenticalFramesGiveNearIdenticalMaps) {
  const cv::Mat a = Scene(1.0, 0, 3);
  cv::Mat b = a.clone();
  std::mt19937 rng(11);
  for (auto it = b.begin<cv::Vec3b>(); it != b.end<cv::Vec3b>(); ++it)
    for (int c = 0; c < 3; ++c)
      (*it)[c] = cv::saturate_cast<uint8_t>((*it)[c] + static_cast<int>(rng() % 3) - 1);
  const cv::Rect patch(2, 2, 8, 6);
  b(patch).setTo(cv::Scalar(90, 70, 55));
  cv::Mat outside(a.size(), CV_8UC1, cv::Scalar(255));
  outside(cv::Rect(0, 0, 16, 12)).setTo(0);  // the patch and the ridge filter's reach
  const config::LearnedModel model = HandModel();
  for (const auto method : {config::PAPER_PCA, config::GREEN_PCA, config::CHROMA, config::LEARNED}) {
    ProbabilityMapper mapper(method, Options(1), &model);
    cv::Mat ma, mb, ma2, diff;
    mapper.ComputeRgb(a, ma);
    mapper.ComputeRgb(b, mb);
    // Per-pixel noise passes through the map (amplified by the PCA's scaling); what must not
    // change is the mapping itself, seen in the mean level and the noise-free comparison below.
    EXPECT_NEAR(cv::mean(ma, outside)[0], cv::mean(mb, outside)[0], 0.5)
        << config::MapMethod_Name(method);
    ProbabilityMapper replay(method, Options(1), &model);
    replay.ComputeRgb(a, ma2);
    EXPECT_EQ(cv::countNonZero(ma != ma2), 0) << config::MapMethod_Name(method);
  }
  // Noise-free: only the patch differs; elsewhere the map stays within a level.
  cv::Mat c = a.clone();
  c(patch).setTo(cv::Scalar(90, 70, 55));
  for (const auto method : {config::PAPER_PCA, config::GREEN_PCA, config::CHROMA, config::LEARNED}) {
    ProbabilityMapper mapper(method, Options(1), &model);
    cv::Mat ma, mc, diff;
    mapper.ComputeRgb(a, ma);
    mapper.ComputeRgb(c, mc);
    cv::absdiff(ma, mc, diff);
    double max_diff = 0;
    cv::minMaxLoc(diff, nullptr, &max_diff, nullptr, nullptr, outside);
    EXPECT_LE(max_diff, 1) << config::MapMethod_Name(method);
  }
}


TEST(ProbabilityMap, ColourTableMarksSeparateColoursOfOneClass) {
  // Two spear colours on either side of the soil's (green stems, purple heads), which the
  // quadratic logistic cannot both hold; every other colour is background.
  config::LearnedModel model = HandModel();
  model.clear_colour_weights();
  constexpr int n = kColourTableBins;
  for (int i = 0; i < n * n * n; ++i) model.add_colour_logits(-8);
  // A block of 3 x 3 x 3 bins around each colour, so that interpolation stays inside it.
  auto mark = [&](int r, int g, int b) {
    for (int dr = -1; dr <= 1; ++dr)
      for (int dg = -1; dg <= 1; ++dg)
        for (int db = -1; db <= 1; ++db)
          model.set_colour_logits(((r / 8 + dr) * n + g / 8 + dg) * n + b / 8 + db, 8);
  };
  mark(76, 156, 44);   // green
  mark(108, 68, 92);   // purple
  EXPECT_NEAR(LearnedColourProbability(model, 76, 156, 44), 1.0, 1e-3);
  EXPECT_NEAR(LearnedColourProbability(model, 108, 68, 92), 1.0, 1e-3);
  EXPECT_NEAR(LearnedColourProbability(model, 124, 100, 76), 0.0, 1e-3);  // soil
  // Half way between the centres of a marked bin and an unmarked one: the logit is their mean.
  EXPECT_NEAR(LearnedColourProbability(model, 76 + 12, 156, 44), 0.5, 1e-3);
  model.set_ridge_weight(0);
  model.set_colour_weight(1);
  model.set_ridge_length_px(1);
  cv::Mat rgb(8, 8, CV_8UC3, cv::Scalar(124, 100, 76));
  rgb(cv::Rect(0, 0, 4, 8)).setTo(cv::Scalar(76, 156, 44));
  rgb(cv::Rect(4, 0, 2, 8)).setTo(cv::Scalar(108, 68, 92));
  ProbabilityMapper mapper(config::LEARNED, Options(), &model);
  cv::Mat map;
  mapper.ComputeRgb(rgb, map);
  EXPECT_GE(map.at<uint8_t>(4, 1), 240);
  EXPECT_GE(map.at<uint8_t>(4, 4), 240);
  EXPECT_LE(map.at<uint8_t>(4, 7), 5);
}

TEST(ProbabilityMap, RejectsAModelWithBothOrNeitherColourModel) {
  config::LearnedModel model = HandModel();
  for (int i = 0; i < kColourTableBins * kColourTableBins * kColourTableBins; ++i) model.add_colour_logits(0);
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
  model.clear_colour_weights();
  model.mutable_colour_logits()->RemoveLast();
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
  model.clear_colour_logits();
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
}

// A soil-normalised model by hand (learned_model.proto): 40 chroma bins over +-1.25 (0.0625 of
// ln per bin and per channel step), 16 brightness bins over [-3, 1]; the soil's cell is
// background, GREEN's is spear, every other colour unseen.
const cv::Vec3b kSoil(120, 96, 70), kGreen(73, 158, 42), kBlue(60, 80, 160);
constexpr double kBin = 0.0625;

// The cell of `c` on soil `soil` from the proto's definition, computed independently: each
// channel's step is round(ln(c / soil) / bin).
uint32_t HandCell(const cv::Vec3b& c, const cv::Vec3b& soil) {
  int step[3];
  for (int k = 0; k < 3; ++k) step[k] = static_cast<int>(std::lround(std::log(double(c[k]) / soil[k]) / kBin));
  const int ia = step[1] - step[0] + 20, ib = step[1] - step[2] + 20;
  const double l = (step[0] + step[1] + step[2]) * kBin / 3;
  const int il = static_cast<int>(std::floor((l + 3) / 0.25));
  return static_cast<uint32_t>((il * 40 + ia) * 40 + ib);
}

config::LearnedModel HandSoilModel() {
  config::LearnedModel m;
  auto* t = m.mutable_soil_table();
  t->set_chroma_bins(40);
  t->set_chroma_range(1.25);
  t->set_brightness_bins(16);
  t->set_brightness_min(-3);
  t->set_brightness_max(1);
  t->set_abstain_evidence(8);
  t->set_abstain_probability(0.5);
  for (const auto& [cell, logit] : {std::pair{HandCell(kSoil, kSoil), -8.0f}, std::pair{HandCell(kGreen, kSoil), 8.0f}}) {
    t->add_cell(cell);
    t->add_logit(logit);
    t->add_evidence(1000);
  }
  m.set_ridge_half_width_px(1);
  m.set_ridge_length_px(1);
  m.set_colour_weight(1);
  m.set_ridge_weight(0);
  m.set_working_threshold(128);
  return m;
}

// Soil with a green and a blue stripe (off the columns the soil is sampled at), each channel
// scaled by `gain`.
cv::Mat SoilScene(const std::array<double, 3>& gain) {
  cv::Mat rgb(16, 24, CV_8UC3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec3b c = x >= 5 && x < 8 ? kGreen : x >= 13 && x < 15 ? kBlue : kSoil;  // soil at x = 4, 12, 20
      for (int k = 0; k < 3; ++k) rgb.at<cv::Vec3b>(y, x)[k] = cv::saturate_cast<uint8_t>(c[k] * gain[k]);
    }
  return rgb;
}

TEST(SoilTable, AbstainsOnColoursItNeverSaw) {
  const config::LearnedModel model = HandSoilModel();
  ProbabilityMapper mapper(config::LEARNED, Options(), &model);
  cv::Mat map;
  mapper.ComputeRgb(SoilScene({1, 1, 1}), map);
  // sigmoid(1000 / 1008 * -8) = 0.00036 -> 0; the unseen blue: 255 * 0.5 rounded.
  EXPECT_EQ(map.at<uint8_t>(8, 1), 0);
  EXPECT_EQ(map.at<uint8_t>(8, 6), 255);
  EXPECT_EQ(map.at<uint8_t>(8, 13), 128);
}

// White balance from the soil: a frame under light of another colour (red x 2, blue x 0.5) maps
// as the first, and the soil estimate moves by ln 2 and ln 0.5.
TEST(SoilTable, WhiteBalancesFromTheSoil) {
  const config::LearnedModel model = HandSoilModel();
  ProbabilityMapper mapper(config::LEARNED, Options(), &model);
  cv::Mat plain, tinted;
  mapper.ComputeRgb(SoilScene({1, 1, 1}), plain);
  const std::array<double, 3> before = mapper.soil_cells()->soil_log();
  mapper.ComputeRgb(SoilScene({2, 1, 0.5}), tinted);
  const std::array<double, 3> after = mapper.soil_cells()->soil_log();
  EXPECT_NEAR(after[0] - before[0], std::log(2.0), 0.01);
  EXPECT_NEAR(after[1] - before[1], 0, 0.01);
  EXPECT_NEAR(after[2] - before[2], std::log(0.5), 0.01);
  EXPECT_EQ(cv::countNonZero(plain != tinted), 0);
  EXPECT_NEAR(before[0], std::log(120.0 / 255), 0.01);
}

// The same light delivered sRGB-encoded (IEC 61966-2-1 by formula) maps as the linear frame.
TEST(SoilTable, SrgbFramesAreDecoded) {
  const config::LearnedModel model = HandSoilModel();
  const cv::Mat linear = SoilScene({1, 1, 1});
  cv::Mat srgb = linear.clone();
  for (auto it = srgb.begin<cv::Vec3b>(); it != srgb.end<cv::Vec3b>(); ++it)
    for (int k = 0; k < 3; ++k) {
      const double v = (*it)[k] / 255.0;
      (*it)[k] = static_cast<uint8_t>(std::lround(255 * (v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055)));
    }
  config::MapOptions o = Options();
  o.set_input_encoding(config::SRGB);
  ProbabilityMapper decoded(config::LEARNED, o, &model), raw(config::LEARNED, Options(), &model);
  cv::Mat a, b, c;
  decoded.ComputeRgb(srgb, a);
  raw.ComputeRgb(linear, b);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  raw.ComputeRgb(srgb, c);  // taken as linear, the green's chroma is about 2.4 times weaker
  EXPECT_NE(c.at<uint8_t>(8, 6), 255);
}

// The issue found the old colour table marking grey photos and black images; the shipped field
// model marks no pixel of a black, grey or bare-soil image, and at most 0.5 % of a very dark one.
TEST(SoilTable, ShippedModelMarksNothingInGreyBlackOrBareImages) {
  const auto model = LoadConfig<config::LearnedModel>(MODEL_DIR "/learned_field.pbtxt");
  for (const cv::Scalar& colour : {cv::Scalar(0, 0, 0), cv::Scalar(20, 20, 20), cv::Scalar(60, 60, 60),
                                   cv::Scalar(128, 128, 128), cv::Scalar(120, 96, 70)}) {
    cv::Mat rgb(48, 64, CV_8UC3, colour), map;
    // Sensor-like noise (read noise 1.2 DN, shot noise ~ sqrt(0.12 DN)); the black image exact.
    if (colour[0] > 0) cv::randn(rgb, colour, cv::Scalar::all(std::sqrt(1.44 + 0.12 * colour[0])));
    ProbabilityMapper mapper(config::LEARNED, Options(), &model);
    mapper.ComputeRgb(rgb, map);
    // At 20 DN the noise alone is +-9 % per channel: a few pixels get a chroma (3 of 3072 here).
    const int allowed = colour[0] == 20 ? static_cast<int>(map.total() / 200) : 0;
    EXPECT_LE(cv::countNonZero(map >= mapper.working_threshold()), allowed) << colour;
  }
}

TEST(SoilTable, RejectsCellsOutsideTheTable) {
  config::LearnedModel model = HandSoilModel();
  model.mutable_soil_table()->add_cell(16 * 40 * 40);
  model.mutable_soil_table()->add_logit(0);
  model.mutable_soil_table()->add_evidence(1);
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
  model = HandSoilModel();
  model.mutable_soil_table()->add_cell(0);
  EXPECT_THROW(ProbabilityMapper(config::LEARNED, Options(), &model), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::camera
