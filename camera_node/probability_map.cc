#include "camera_node/probability_map.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "common/frame_decode.h"

namespace asparagus::camera {
namespace {

// BT.601 studio-range YCbCr (as MATLAB's rgb2ycbcr on uint8), coefficients * 65536 / 255.
constexpr int32_t kYr = 16829, kYg = 33039, kYb = 6416;
constexpr int32_t kCbr = -9714, kCbg = -19071, kCbb = 28784;
constexpr int32_t kCrr = 28784, kCrg = -24103, kCrb = -4681;
constexpr int32_t kHalf = 1 << 15;

// Map = 128 + kPcaLevelsPerSigma * projection / sigma.
constexpr double kPcaLevelsPerSigma = 32;
constexpr int kPcaFraction = 6;  // fixed-point bits of the PCA lookup tables

inline uint8_t Clamp8(int32_t v) { return static_cast<uint8_t>(std::clamp(v, 0, 255)); }

__attribute__((target_clones("avx2", "default"))) void ChromaRow(
    const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, int32_t wr, int32_t wg,
    int32_t wb, int32_t offset, uint8_t* out) {
  for (int x = 0; x < n; ++x) {
    const int32_t v = (wr * r[x] + wg * g[x] + wb * b[x] - offset + 128) >> 8;
    out[x] = static_cast<uint8_t>(std::clamp(v, 0, 255));
  }
}

__attribute__((target_clones("avx2", "default"))) void YCbCrRow(const uint8_t* r,
                                                                 const uint8_t* g,
                                                                 const uint8_t* b, int n,
                                                                 uint8_t* y, uint8_t* cb,
                                                                 uint8_t* cr) {
  for (int x = 0; x < n; ++x) {
    const int32_t R = r[x], G = g[x], B = b[x];
    y[x] = static_cast<uint8_t>((kYr * R + kYg * G + kYb * B + (16 << 16) + kHalf) >> 16);
    cb[x] = static_cast<uint8_t>((kCbr * R + kCbg * G + kCbb * B + (128 << 16) + kHalf) >> 16);
    cr[x] = static_cast<uint8_t>((kCrr * R + kCrg * G + kCrb * B + (128 << 16) + kHalf) >> 16);
  }
}

void PcaRow(const uint8_t* y, const uint8_t* cb, const uint8_t* cr, int n,
            const std::array<std::array<int32_t, 256>, 3>& lut, uint8_t* out) {
  const int32_t* l0 = lut[0].data();
  const int32_t* l1 = lut[1].data();
  const int32_t* l2 = lut[2].data();
  constexpr int32_t base = (128 << kPcaFraction) + (1 << (kPcaFraction - 1));
  for (int x = 0; x < n; ++x) {
    out[x] = Clamp8((l0[y[x]] + l1[cb[x]] + l2[cr[x]] + base) >> kPcaFraction);
  }
}

// PcaRow for gamma 1.5 without lookups: (k / 255)^1.5 = t sqrt(t) vectorises, so the whole row
// is computed in float lanes. scale = levels per unit projection; bias = 128 - scale a.mean.
__attribute__((target_clones("avx2", "default"))) void PcaRowGamma15(
    const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, float a0, float a1, float a2,
    float bias, uint8_t* out) {
  constexpr float k = 1.0f / 255;
  for (int x = 0; x < n; ++x) {
    const int32_t R = r[x], G = g[x], B = b[x];
    const float y = static_cast<float>((kYr * R + kYg * G + kYb * B + (16 << 16) + kHalf) >> 16) * k;
    const float cb =
        static_cast<float>((kCbr * R + kCbg * G + kCbb * B + (128 << 16) + kHalf) >> 16) * k;
    const float cr =
        static_cast<float>((kCrr * R + kCrg * G + kCrb * B + (128 << 16) + kHalf) >> 16) * k;
    const float v = bias + a0 * y * std::sqrt(y) + a1 * cb * std::sqrt(cb) + a2 * cr * std::sqrt(cr);
    out[x] = static_cast<uint8_t>(std::min(std::max(v + 0.5f, 0.0f), 255.0f));
  }
}

void LutRow(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, const uint8_t* lut,
            uint8_t* out) {
  for (int x = 0; x < n; ++x) {
    out[x] = lut[((r[x] >> 2) << 12) | ((g[x] >> 2) << 6) | (b[x] >> 2)];
  }
}

__attribute__((target_clones("avx2", "default"))) void RidgeRow(const uint8_t* c, int n, int d,
                                                                 int32_t wc, int32_t wr,
                                                                 uint8_t* out) {
  // Interior first (vectorisable), borders clamp the neighbour index.
  auto one = [&](int x, int32_t left, int32_t right) {
    const int32_t centre = c[x];
    const int32_t ridge = std::max(0, centre - ((left + right + 1) >> 1));
    out[x] = static_cast<uint8_t>(std::clamp((wc * centre + wr * ridge + 128) >> 8, 0, 255));
  };
  const int lo = std::min(d, n), hi = std::max(lo, n - d);
  for (int x = 0; x < lo; ++x) one(x, c[std::max(0, x - d)], c[std::min(n - 1, x + d)]);
  for (int x = lo; x < hi; ++x) {
    const int32_t centre = c[x];
    const int32_t ridge = std::max(0, centre - ((c[x - d] + c[x + d] + 1) >> 1));
    out[x] = static_cast<uint8_t>(std::clamp((wc * centre + wr * ridge + 128) >> 8, 0, 255));
  }
  for (int x = hi; x < n; ++x) one(x, c[std::max(0, x - d)], c[std::min(n - 1, x + d)]);
}

void AddRow(const uint8_t* row, int n, uint16_t* sum) {
  for (int x = 0; x < n; ++x) sum[x] = static_cast<uint16_t>(sum[x] + row[x]);
}

__attribute__((target_clones("avx2", "default"))) void SlideRow(const uint8_t* in, const uint8_t* out, int n,
                                                                uint16_t* sum) {
  for (int x = 0; x < n; ++x) sum[x] = static_cast<uint16_t>(sum[x] + in[x] - out[x]);
}

// Rounded sum / length (as cv::blur: an odd length never ties, and float's error is far below
// the 1 / (2 length) margin to a tie).
__attribute__((target_clones("avx2", "default"))) void MeanRow(const uint16_t* sum, int n, int length,
                                                               uint8_t* out) {
  const float scale = 1.0f / static_cast<float>(length);
  for (int x = 0; x < n; ++x) out[x] = static_cast<uint8_t>(static_cast<float>(sum[x]) * scale + 0.5f);
}

struct FrameRows {
  const Frame& frame;
  void operator()(int y, uint8_t* r, uint8_t* g, uint8_t* b) const { BinRow(frame, y, r, g, b); }
};

struct RgbRows {
  const cv::Mat& rgb;
  void operator()(int y, uint8_t* r, uint8_t* g, uint8_t* b) const {
    const uint8_t* s = rgb.ptr<uint8_t>(y);
    for (int x = 0; x < rgb.cols; ++x) {
      r[x] = s[3 * x];
      g[x] = s[3 * x + 1];
      b[x] = s[3 * x + 2];
    }
  }
};

// Green in (Y, Cb, Cr): low Cb and low Cr against soil; brightness carries no information.
const Eigen::Vector3d kGreenDirection = Eigen::Vector3d(0, -1, -1).normalized();

// Fixed-point steps per chroma bin of SoilCells (a sixteenth of a bin).
constexpr int kCellFraction = 4;
constexpr int kSoilSampleStride = 8;

void DecodeRow(const std::array<uint8_t, 256>& lut, int n, uint8_t* r, uint8_t* g, uint8_t* b) {
  for (int x = 0; x < n; ++x) r[x] = lut[r[x]], g[x] = lut[g[x]], b[x] = lut[b[x]];
}

// Level of each pixel from its three soil steps (SoilCells): the 64^3 table is indexed like
// the 64^3 colour table of LutRow.
void StepLevelRow(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n,
                  const std::array<std::array<uint8_t, 256>, 3>& steps, const uint8_t* levels, uint8_t* out) {
  const uint8_t *sr = steps[0].data(), *sg = steps[1].data(), *sb = steps[2].data();
  for (int x = 0; x < n; ++x) out[x] = levels[(sr[r[x]] << 12) | (sg[g[x]] << 6) | sb[b[x]]];
}

}  // namespace

double SrgbToLinear(double code) {
  const double v = std::clamp(code / 255, 0.0, 1.0);
  return 255 * (v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4));
}

SoilCells::SoilCells(const config::SoilNormalisedTable& t, config::ColourEncoding encoding) {
  const int nb = static_cast<int>(t.chroma_bins()), nl = static_cast<int>(t.brightness_bins());
  if (nb < 2 || nl < 1 || !(t.chroma_range() > 0) || !(t.brightness_max() > t.brightness_min()))
    throw std::invalid_argument("learned model: soil_table needs chroma_bins >= 2, brightness_bins >= 1, "
                                "chroma_range > 0 and brightness_max > brightness_min");
  cells_ = nl * nb * nb;
  const double bin = 2 * t.chroma_range() / nb;  // one step per channel
  unit_ = (1 << kCellFraction) / bin;
  for (int k = 0; k < 256; ++k) {
    const double code = k == 0 ? 0.5 : k;
    const double linear = encoding == config::SRGB ? SrgbToLinear(code) : code;
    log_[k] = static_cast<int32_t>(std::lround(unit_ * std::log(linear / 255)));
  }
  // Steps s = 0..63 stand for (s - 32) bins of ln relative to the soil: a = (g - r) bins,
  // b = (g - b) bins, l = (r + g + b - 96) bin / 3.
  constexpr int n = kSoilSteps, centre = kSoilSteps / 2;
  const double l_width = (t.brightness_max() - t.brightness_min()) / nl;
  step_cells_.resize(n * n * n);
  for (int r = 0; r < n; ++r)
    for (int g = 0; g < n; ++g)
      for (int b = 0; b < n; ++b) {
        const int ia = std::clamp(g - r + nb / 2, 0, nb - 1), ib = std::clamp(g - b + nb / 2, 0, nb - 1);
        const double l = (r + g + b - 3 * centre) * bin / 3;
        const int il = std::clamp(static_cast<int>(std::floor((l - t.brightness_min()) / l_width)), 0, nl - 1);
        step_cells_[(r * n + g) * n + b] = static_cast<uint16_t>((il * nb + ia) * nb + ib);
      }
}

template <class RowSource>
void SoilCells::Estimate(RowSource&& row, int w, int h) {
  for (auto* v : {&r_, &g_, &b_}) v->resize(w);
  for (auto& v : sample_) v.clear();
  const int stride = std::min({kSoilSampleStride, w, h});
  for (int y = stride / 2; y < h; y += stride) {
    row(y, r_.data(), g_.data(), b_.data());
    for (int x = stride / 2; x < w; x += stride) {
      sample_[0].push_back(log_[r_[x]]), sample_[1].push_back(log_[g_[x]]), sample_[2].push_back(log_[b_[x]]);
    }
  }
  constexpr int32_t half_step = 1 << (kCellFraction - 1), centre = kSoilSteps / 2;
  for (int c = 0; c < 3; ++c) {
    auto& v = sample_[c];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    median_[c] = v[v.size() / 2];
    for (int k = 0; k < 256; ++k) {
      const int32_t step = ((log_[k] - median_[c] + half_step) >> kCellFraction) + centre;  // rounded
      steps_[c][k] = static_cast<uint8_t>(std::clamp(step, 0, kSoilSteps - 1));
    }
  }
}

std::array<double, 3> SoilCells::soil_log() const {
  return {median_[0] / unit_, median_[1] / unit_, median_[2] / unit_};
}

void SoilCells::StepRow(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, uint32_t* out) const {
  for (int x = 0; x < n; ++x) out[x] = (steps_[0][r[x]] << 12) | (steps_[1][g[x]] << 6) | steps_[2][b[x]];
}

void SoilCells::Row(const uint8_t* r, const uint8_t* g, const uint8_t* b, int n, uint16_t* cells) const {
  for (int x = 0; x < n; ++x)
    cells[x] = step_cells_[(steps_[0][r[x]] << 12) | (steps_[1][g[x]] << 6) | steps_[2][b[x]]];
}

cv::Mat SoilNormalisedCells(const config::SoilNormalisedTable& geometry, config::ColourEncoding encoding,
                            const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("SoilNormalisedCells: needs a non-empty CV_8UC3 image");
  SoilCells cells(geometry, encoding);
  std::vector<uint8_t> r(rgb.cols), g(rgb.cols), b(rgb.cols);
  auto row = [&](int y, uint8_t* rr, uint8_t* gg, uint8_t* bb) {
    const uint8_t* s = rgb.ptr<uint8_t>(y);
    for (int x = 0; x < rgb.cols; ++x) rr[x] = s[3 * x], gg[x] = s[3 * x + 1], bb[x] = s[3 * x + 2];
  };
  cells.Estimate(row, rgb.cols, rgb.rows);
  cv::Mat out(rgb.rows, rgb.cols, CV_16UC1);
  for (int y = 0; y < rgb.rows; ++y) {
    row(y, r.data(), g.data(), b.data());
    cells.Row(r.data(), g.data(), b.data(), rgb.cols, out.ptr<uint16_t>(y));
  }
  return out;
}

std::array<double, 7> LearnedFeatures(double r, double g, double b) {
  const double s = r + g + b + 3;
  const double rn = r / s, gn = g / s;
  return {1, rn, gn, rn * rn, gn * gn, rn * gn, s / 768};
}

double LearnedColourProbability(const config::LearnedModel& model, double r, double g, double b) {
  double z = 0;
  if (model.colour_logits_size() > 0) {
    constexpr int n = kColourTableBins;
    constexpr double width = 256.0 / n;
    int i0[3];
    double t[3];
    const double v[3] = {r, g, b};
    for (int c = 0; c < 3; ++c) {
      const double u = std::clamp(v[c] / width - 0.5, 0.0, n - 1.0);
      i0[c] = std::min(static_cast<int>(u), n - 2);
      t[c] = u - i0[c];
    }
    for (int corner = 0; corner < 8; ++corner) {
      double w = 1;
      int index = 0;
      for (int c = 0; c < 3; ++c) {
        const int bit = (corner >> c) & 1;
        w *= bit ? t[c] : 1 - t[c];
        index = index * n + i0[c] + bit;
      }
      z += w * model.colour_logits(index);
    }
  } else {
    const auto f = LearnedFeatures(r, g, b);
    for (int i = 0; i < 7; ++i) z += model.colour_weights(i) * f[i];
  }
  return 1 / (1 + std::exp(-z));
}

void CheckLearnedModel(const config::LearnedModel& m) {
  constexpr int table_size = kColourTableBins * kColourTableBins * kColourTableBins;
  const bool weights = m.colour_weights_size() == 7, table = m.colour_logits_size() == table_size;
  const bool soil = m.has_soil_table();
  if (weights + table + soil != 1 || (m.colour_weights_size() != 0 && !weights) ||
      (m.colour_logits_size() != 0 && !table))
    throw std::invalid_argument("learned model: needs one of 7 colour_weights, " +
                                std::to_string(table_size) + " colour_logits or a soil_table, has " +
                                std::to_string(m.colour_weights_size()) + ", " +
                                std::to_string(m.colour_logits_size()) + " and " +
                                (soil ? "a soil_table" : "no soil_table"));
  if (soil) {
    const auto& t = m.soil_table();
    const int64_t cells = int64_t{t.brightness_bins()} * t.chroma_bins() * t.chroma_bins();
    if (t.logit_size() != t.cell_size() || t.evidence_size() != t.cell_size())
      throw std::invalid_argument("learned model: soil_table needs as many logit and evidence as cell values");
    for (const uint32_t c : t.cell())
      if (c >= cells)
        throw std::invalid_argument("learned model: soil_table cell " + std::to_string(c) + " is not below " +
                                    std::to_string(cells) + " (brightness_bins x chroma_bins^2)");
  }
  if (!m.has_ridge_half_width_px() || !m.has_ridge_length_px() || !m.has_colour_weight() ||
      !m.has_ridge_weight() || !m.has_working_threshold())
    throw std::invalid_argument("learned model: ridge_half_width_px, ridge_length_px, "
                                "colour_weight, ridge_weight and working_threshold are required");
  if (m.ridge_length_px() % 2 == 0)
    throw std::invalid_argument("learned model: ridge_length_px must be odd (centred filter), is " +
                                std::to_string(m.ridge_length_px()));
}

int WorkingThreshold(config::MapMethod method, const config::MapOptions& options,
                     const config::LearnedModel* model) {
  if (options.has_working_threshold()) return static_cast<int>(options.working_threshold());
  switch (method) {
    case config::PAPER_PCA:
    case config::GREEN_PCA:
      return 128 + 2 * static_cast<int>(kPcaLevelsPerSigma);
    case config::LEARNED:
      return model ? static_cast<int>(model->working_threshold()) : 128;
    default:
      return 128;
  }
}

ProbabilityMapper::ProbabilityMapper(config::MapMethod method, const config::MapOptions& options,
                                     const config::LearnedModel* model)
    : method_(method), options_(options) {
  if (options.has_input_encoding() && options.input_encoding() != config::COLOUR_ENCODING_UNSPECIFIED)
    encoding_ = options.input_encoding();
  const bool soil_model = method == config::LEARNED && model && model->has_soil_table();
  if (encoding_ == config::SRGB && !soil_model) {  // the soil table decodes in its own tables
    decode_.emplace();
    for (int k = 0; k < 256; ++k) (*decode_)[k] = static_cast<uint8_t>(std::lround(SrgbToLinear(k)));
  }
  switch (method) {
    case config::PAPER_PCA:
    case config::GREEN_PCA:
      for (int k = 0; k < 256; ++k) gamma_lut_[k] = std::pow(k / 255.0, options.pca_gamma());
      break;
    case config::CHROMA: {
      std::array<double, 3> w{};
      if (options.chroma_projection() == config::EXCESS_GREEN) {
        w = {-1, 2, -1};
      } else if (options.chroma_projection() == config::NEG_CB_CR) {
        w = {-74.203 / 255, 167.989 / 255, -93.786 / 255};
      } else {
        throw std::invalid_argument("map options: chroma_projection is unspecified");
      }
      const double scale = options.chroma_gain() * 256;
      for (int i = 0; i < 3; ++i) chroma_weights_[i] = static_cast<int32_t>(std::lround(w[i] * scale));
      // Centred: level 128 at the offset, so both sides keep their order (no clipping of the
      // background to one value, which would tie it for the ROC).
      chroma_offset_ = static_cast<int32_t>(std::lround(options.chroma_offset() * scale - 128 * 256));
      break;
    }
    case config::LEARNED: {
      if (!model) throw std::invalid_argument("map method LEARNED needs a model (classifier_file)");
      CheckLearnedModel(*model);
      model_ = *model;
      if (model_.has_soil_table()) {
        BuildSoilLut();
        break;
      }
      colour_lut_.resize(64 * 64 * 64);
      for (int r = 0; r < 64; ++r)
        for (int g = 0; g < 64; ++g)
          for (int b = 0; b < 64; ++b)
            colour_lut_[(r << 12) | (g << 6) | b] = static_cast<uint8_t>(std::lround(
                255 * LearnedColourProbability(model_, 4 * r + 1.5, 4 * g + 1.5, 4 * b + 1.5)));
      break;
    }
    default:
      throw std::invalid_argument("map method " + std::to_string(static_cast<int>(method)) +
                                  " is unspecified or unknown");
  }
  working_threshold_ = WorkingThreshold(method, options, model);
}

void ProbabilityMapper::BuildSoilLut() {
  const config::SoilNormalisedTable& t = model_.soil_table();
  soil_.emplace(t, encoding_);
  const double p0 = t.abstain_probability(), abstain_logit = std::log(p0 / (1 - p0));
  auto level = [](double logit) { return static_cast<uint8_t>(std::lround(255 / (1 + std::exp(-logit)))); };
  std::vector<uint8_t> cell_levels(soil_->cell_count(), level(abstain_logit));
  for (int i = 0; i < t.cell_size(); ++i) {
    const double w = t.evidence(i) / (t.evidence(i) + t.abstain_evidence());
    cell_levels[t.cell(i)] = level(w * t.logit(i) + (1 - w) * abstain_logit);
  }
  soil_levels_.resize(soil_->step_cells().size());
  for (size_t i = 0; i < soil_levels_.size(); ++i) soil_levels_[i] = cell_levels[soil_->step_cells()[i]];
}

void ProbabilityMapper::Reset() {
  have_smoothed_ = false;
  pca_ = PcaState{};
}

void ProbabilityMapper::Compute(const Frame& frame, cv::Mat& map) {
  CheckFrame(frame);
  Run(FrameRows{frame}, frame.raw.cols / 2, frame.raw.rows / 2, map);
}

void ProbabilityMapper::ComputeRgb(const cv::Mat& rgb, cv::Mat& map) {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("ComputeRgb: needs a non-empty CV_8UC3 image, got type " +
                                std::to_string(rgb.type()));
  Run(RgbRows{rgb}, rgb.cols, rgb.rows, map);
}

template <class RowSource>
void ProbabilityMapper::UpdatePca(RowSource& source, int w, int h) {
  const int stride = static_cast<int>(options_.pca_sample_stride());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();
  double count = 0;
  for (int y = 0; y < h; y += stride) {
    source(y, r_.data(), g_.data(), b_.data());
    YCbCrRow(r_.data(), g_.data(), b_.data(), w, t0_.data(), t1_.data(), t2_.data());
    for (int x = 0; x < w; x += stride) {
      const Eigen::Vector3d f(gamma_lut_[t0_[x]], gamma_lut_[t1_[x]], gamma_lut_[t2_[x]]);
      sum += f;
      moment.noalias() += f * f.transpose();
      count += 1;
    }
  }
  Eigen::Vector3d mean = sum / count;
  moment /= count;
  if (method_ == config::GREEN_PCA) {
    const double alpha = options_.green_pca_smoothing();
    if (have_smoothed_) {
      smoothed_mean_ = (1 - alpha) * smoothed_mean_ + alpha * mean;
      smoothed_moment_ = (1 - alpha) * smoothed_moment_ + alpha * moment;
    } else {
      smoothed_mean_ = mean;
      smoothed_moment_ = moment;
    }
    mean = smoothed_mean_;
    moment = smoothed_moment_;
  }
  const Eigen::Matrix3d cov = moment - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d axis;
  if (method_ == config::PAPER_PCA) {
    // Eigenvalues ascend: column 1 is the second principal axis. The paper leaves its sign open;
    // fix it deterministically (largest component positive) so replays agree.
    axis = eig.eigenvectors().col(1);
    Eigen::Index largest;
    axis.cwiseAbs().maxCoeff(&largest);
    if (axis(largest) < 0) axis = -axis;
  } else {
    Eigen::Index best = 0;
    (eig.eigenvectors().transpose() * kGreenDirection).cwiseAbs().maxCoeff(&best);
    axis = eig.eigenvectors().col(best);
    if (axis.dot(kGreenDirection) < 0) axis = -axis;
    if (have_smoothed_ && pca_.axis.squaredNorm() > 0) {
      const double alpha = options_.green_pca_smoothing();
      axis = ((1 - alpha) * pca_.axis + alpha * axis).normalized();
    }
    have_smoothed_ = true;
  }
  pca_.mean = mean;
  pca_.covariance = cov;
  pca_.axis = axis;
  pca_.sigma = std::sqrt(std::max(axis.dot(cov * axis), 1e-12));
  const double scale = kPcaLevelsPerSigma / pca_.sigma * (1 << kPcaFraction);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 256; ++k)
      pca_lut_[c][k] =
          static_cast<int32_t>(std::lround(scale * axis(c) * (gamma_lut_[k] - mean(c))));
}

template <class RowSource>
void ProbabilityMapper::Run(RowSource&& raw_source, int w, int h, cv::Mat& map) {
  map.create(h, w, CV_8UC1);
  for (auto* v : {&r_, &g_, &b_, &t0_, &t1_, &t2_}) v->resize(w);
  auto source = [&](int y, uint8_t* r, uint8_t* g, uint8_t* b) {
    raw_source(y, r, g, b);
    if (decode_) DecodeRow(*decode_, w, r, g, b);
  };
  switch (method_) {
    case config::CHROMA:
      for (int y = 0; y < h; ++y) {
        source(y, r_.data(), g_.data(), b_.data());
        ChromaRow(r_.data(), g_.data(), b_.data(), w, chroma_weights_[0], chroma_weights_[1],
                  chroma_weights_[2], chroma_offset_, map.ptr<uint8_t>(y));
      }
      break;
    case config::PAPER_PCA:
    case config::GREEN_PCA:
      UpdatePca(source, w, h);
      if (options_.pca_gamma() == 1.5) {
        const double scale = kPcaLevelsPerSigma / pca_.sigma;
        const float bias = static_cast<float>(128 - scale * pca_.axis.dot(pca_.mean));
        const Eigen::Vector3f a = (scale * pca_.axis).cast<float>();
        for (int y = 0; y < h; ++y) {
          source(y, r_.data(), g_.data(), b_.data());
          PcaRowGamma15(r_.data(), g_.data(), b_.data(), w, a(0), a(1), a(2), bias,
                        map.ptr<uint8_t>(y));
        }
        break;
      }
      for (int y = 0; y < h; ++y) {
        source(y, r_.data(), g_.data(), b_.data());
        YCbCrRow(r_.data(), g_.data(), b_.data(), w, t0_.data(), t1_.data(), t2_.data());
        PcaRow(t0_.data(), t1_.data(), t2_.data(), w, pca_lut_, map.ptr<uint8_t>(y));
      }
      break;
    default: {  // LEARNED
      colour_.create(h, w, CV_8UC1);
      if (soil_) {
        soil_->Estimate(source, w, h);
        for (int y = 0; y < h; ++y) {
          source(y, r_.data(), g_.data(), b_.data());
          StepLevelRow(r_.data(), g_.data(), b_.data(), w, soil_->steps(), soil_levels_.data(),
                       colour_.ptr<uint8_t>(y));
        }
      } else {
        for (int y = 0; y < h; ++y) {
          source(y, r_.data(), g_.data(), b_.data());
          LutRow(r_.data(), g_.data(), b_.data(), w, colour_lut_.data(), colour_.ptr<uint8_t>(y));
        }
      }
      const int length = static_cast<int>(model_.ridge_length_px()), half = length / 2;
      const auto wc = static_cast<int32_t>(std::lround(model_.colour_weight() * 256));
      const auto wr = static_cast<int32_t>(std::lround(model_.ridge_weight() * 256));
      const int d = static_cast<int>(model_.ridge_half_width_px());
      // The vertical mean over `length` rows (edge rows repeat), from running column sums.
      column_sum_.assign(w, 0);
      mean_.resize(w);
      auto row = [&](int y) { return colour_.ptr<uint8_t>(std::clamp(y, 0, h - 1)); };
      for (int k = -half; k <= half; ++k) AddRow(row(k), w, column_sum_.data());
      for (int y = 0; y < h; ++y) {
        MeanRow(column_sum_.data(), w, length, mean_.data());
        RidgeRow(mean_.data(), w, d, wc, wr, map.ptr<uint8_t>(y));
        if (y + 1 < h) SlideRow(row(y + half + 1), row(y - half), w, column_sum_.data());
      }
    }
  }
}

}  // namespace asparagus::camera
