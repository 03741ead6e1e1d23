#include "camera_node/probability_map.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "camera_node/decode.h"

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

}  // namespace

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
  if (weights == table || (m.colour_weights_size() != 0 && !weights) ||
      (m.colour_logits_size() != 0 && !table))
    throw std::invalid_argument("learned model: needs either 7 colour_weights or " +
                                std::to_string(table_size) + " colour_logits, has " +
                                std::to_string(m.colour_weights_size()) + " and " +
                                std::to_string(m.colour_logits_size()));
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
void ProbabilityMapper::Run(RowSource&& source, int w, int h, cv::Mat& map) {
  map.create(h, w, CV_8UC1);
  for (auto* v : {&r_, &g_, &b_, &t0_, &t1_, &t2_}) v->resize(w);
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
      for (int y = 0; y < h; ++y) {
        source(y, r_.data(), g_.data(), b_.data());
        LutRow(r_.data(), g_.data(), b_.data(), w, colour_lut_.data(), colour_.ptr<uint8_t>(y));
      }
      const int length = static_cast<int>(model_.ridge_length_px());
      if (length > 1) {
        cv::blur(colour_, vertical_, cv::Size(1, length), cv::Point(-1, -1), cv::BORDER_REPLICATE);
      } else {
        vertical_ = colour_;
      }
      const auto wc = static_cast<int32_t>(std::lround(model_.colour_weight() * 256));
      const auto wr = static_cast<int32_t>(std::lround(model_.ridge_weight() * 256));
      const int d = static_cast<int>(model_.ridge_half_width_px());
      for (int y = 0; y < h; ++y)
        RidgeRow(vertical_.ptr<uint8_t>(y), w, d, wc, wr, map.ptr<uint8_t>(y));
    }
  }
}

}  // namespace asparagus::camera
