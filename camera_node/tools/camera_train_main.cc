// camera_train: fits the LEARNED map's model (camera_node/learned_model.proto) to labelled
// images: simulator datasets (sim/README.md; render them with sim_render --labels) and/or a
// user's photos with PNG masks (255 spear, 0 background, 128 ignore).
//
//   camera_train [--dataset DIR ...] [--images DIR --masks DIR [--encoding linear|srgb]] ...
//                -o model.pbtxt [--frames N] [--samples N] [--seed N] [--colour soil|table|logistic]
//
// Images are binned 2x2 like camera frames. A dataset's encoding is its rig's; photos are srgb
// unless --encoding (which applies to the --images that follow it) says otherwise.
// 1. Colour, one of:
//    soil (the default): the soil-normalised table of learned_model.proto (40 x 40 chroma bins
//    over +-1.25, 32 brightness bins over [-3, 1]): class-conditional counts of every labelled
//    binned pixel, smoothed by one [1 2 1] pass per axis, logit = log(p(cell | spear) /
//    p(cell | background)) (class-balanced, 0.5 pixel added to each count) clamped to [-8, 8];
//    evidence = the smoothed count of both classes; cells with evidence < 0.25 are left out
//    (they abstain: probability 0.5, with abstain_evidence 8 pixels). Weeds, fern stalks and
//    hoses are left out of these counts (a weed can have a spear's very colour).
//    table: class-conditional histograms on a 32^3 grid of the raw 8-bit RGB, as above but
//    colours seen fewer than twice count as background (-8).
//    logistic: a logistic regression on the chromaticity features of learned_model.proto, fitted
//    by Newton's method (class-balanced, small L2) to up to --samples pixels per class (seeded).
// 2. Shape: the colour weight, the ridge half width and length and the ridge weight are chosen on
//    a grid by the worst per-source ROC AUC plus the pooled IoU at the pooled IoU-optimal
//    threshold (the working threshold, at most 240). Frames: up to --frames per camera and
//    dataset, evenly spread.
// Deterministic for given inputs and seed.
#include <google/protobuf/text_format.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "common/frame_decode.h"
#include "camera_node/probability_map.h"
#include "camera_node/tools/evaluation.h"
#include "common/node_main.h"

namespace {

using namespace asparagus;
using namespace asparagus::camera;

struct Example {
  cv::Mat map_input;  // binned RGB
  cv::Mat labels;     // binned labels
  // The labels the colour model learns from: weeds, fern stalks and hoses ignored (255), since
  // weeds and grass can have a spear's very colour; shape (the ridge term, fusion) tells them.
  cv::Mat colour_labels;
  config::ColourEncoding encoding = config::LINEAR;
  int source = 0;  // which dataset or image folder
};

constexpr const char* kUsage =
    "usage: camera_train [--dataset DIR ...] [--images DIR --masks DIR [--encoding linear|srgb]] ...\n"
    "                    -o model.pbtxt [--frames N] [--samples N] [--seed N] [--colour soil|table|logistic]\n";

int Usage(const std::string& problem) {
  std::fprintf(stderr, "camera_train: %s\n%s", problem.c_str(), kUsage);
  return 2;
}

// Passes of the [1 2 1] smoothing of the soil table's counts.
constexpr int kSoilSmoothing = 1;

// The geometry of the soil-normalised table camera_train writes.
config::SoilNormalisedTable SoilGeometry() {
  config::SoilNormalisedTable t;
  t.set_chroma_bins(40);
  t.set_chroma_range(1.25);
  t.set_brightness_bins(32);
  t.set_brightness_min(-3);
  t.set_brightness_max(1);
  t.set_abstain_evidence(8);
  t.set_abstain_probability(0.5);
  return t;
}

// One [1 2 1] / 4 pass along each axis of a table of dims[0] x dims[1] x dims[2] (edges repeat).
void Smooth(std::vector<double>& c, const std::array<int, 3>& dims) {
  const int strides[3] = {dims[1] * dims[2], dims[2], 1};
  for (int axis = 0; axis < 3; ++axis) {
    const int stride = strides[axis], n = dims[axis];
    std::vector<double> out(c.size());
    for (size_t i = 0; i < c.size(); ++i) {
      const int k = static_cast<int>(i / stride) % n;
      const double lo = c[k > 0 ? i - stride : i], hi = c[k < n - 1 ? i + stride : i];
      out[i] = 0.25 * lo + 0.5 * c[i] + 0.25 * hi;
    }
    c.swap(out);
  }
}

config::SoilNormalisedTable SoilTable(const std::vector<Example>& examples) {
  config::SoilNormalisedTable t = SoilGeometry();
  const int nb = static_cast<int>(t.chroma_bins()), nl = static_cast<int>(t.brightness_bins());
  const size_t size = static_cast<size_t>(nl) * nb * nb;
  std::vector<double> counts[2] = {std::vector<double>(size, 0), std::vector<double>(size, 0)};
  double total[2] = {0, 0};
  for (const auto& e : examples) {
    const cv::Mat cells = SoilNormalisedCells(t, e.encoding, e.map_input);
    for (int y = 0; y < e.colour_labels.rows; ++y)
      for (int x = 0; x < e.colour_labels.cols; ++x) {
        const int l = e.colour_labels.at<uint8_t>(y, x);
        if (l > 1) continue;
        counts[l][cells.at<uint16_t>(y, x)] += 1;
        total[l] += 1;
      }
  }
  if (total[0] == 0 || total[1] == 0) throw std::runtime_error("the labels hold no spear or no background pixels");
  std::printf("pixels: %.0f spear, %.0f background\n", total[1], total[0]);
  for (int pass = 0; pass < kSoilSmoothing; ++pass)
    for (auto& c : counts) Smooth(c, {nl, nb, nb});
  for (size_t i = 0; i < size; ++i) {
    const double evidence = counts[0][i] + counts[1][i];
    if (evidence < 0.25) continue;
    const double p1 = (counts[1][i] + 0.5) / total[1], p0 = (counts[0][i] + 0.5) / total[0];
    t.add_cell(static_cast<uint32_t>(i));
    t.add_logit(static_cast<float>(std::round(std::clamp(std::log(p1 / p0), -8.0, 8.0) * 100) / 100));
    t.add_evidence(static_cast<float>(std::round(evidence * 10) / 10));
  }
  return t;
}

// The logistic colour model: Newton's method on the class-balanced logistic loss over up to
// `samples` reservoir-sampled pixels per class.
Eigen::VectorXd LogisticWeights(const std::vector<Example>& examples, int samples, unsigned seed) {
  // Reservoir samples of each class.
  std::mt19937 rng(seed);
  std::vector<cv::Vec3b> classes[2];
  double seen[2] = {0, 0};
  for (const auto& e : examples)
    for (int y = 0; y < e.labels.rows; ++y)
      for (int x = 0; x < e.labels.cols; ++x) {
        const int l = e.labels.at<uint8_t>(y, x);
        if (l > 1) continue;
        seen[l] += 1;
        auto& c = classes[l];
        if (c.size() < static_cast<size_t>(samples)) {
          c.push_back(e.map_input.at<cv::Vec3b>(y, x));
        } else {
          const auto j = std::uniform_int_distribution<uint64_t>(0, static_cast<uint64_t>(seen[l]) - 1)(rng);
          if (j < c.size()) c[j] = e.map_input.at<cv::Vec3b>(y, x);
        }
      }
  if (classes[0].empty() || classes[1].empty())
    throw std::runtime_error("the labels hold no spear or no background pixels");
  std::printf("pixels: %.0f spear, %.0f background; fitting on %zu + %zu\n", seen[1], seen[0],
              classes[1].size(), classes[0].size());

  // Newton's method on the class-balanced logistic loss.
  Eigen::VectorXd w = Eigen::VectorXd::Zero(7);
  for (int iteration = 0; iteration < 25; ++iteration) {
    Eigen::MatrixXd hessian = 1e-4 * Eigen::MatrixXd::Identity(7, 7);
    Eigen::VectorXd gradient = 1e-4 * w;
    for (int l = 0; l < 2; ++l) {
      const double weight = 0.5 / static_cast<double>(classes[l].size());
      for (const auto& p : classes[l]) {
        const auto fa = LearnedFeatures(p[0], p[1], p[2]);
        const Eigen::Map<const Eigen::Matrix<double, 7, 1>> f(fa.data());
        const double prob = 1 / (1 + std::exp(-w.dot(f)));
        gradient += weight * (prob - l) * f;
        hessian += weight * prob * (1 - prob) * f * f.transpose();
      }
    }
    const Eigen::VectorXd step = hessian.ldlt().solve(gradient);
    w -= step;
    if (step.norm() < 1e-8) break;
  }

  return w;
}

// The colour table of learned_model.proto from every labelled pixel of the examples.
std::vector<float> ColourTable(const std::vector<Example>& examples) {
  constexpr int n = kColourTableBins, size = n * n * n;
  constexpr int shift = 8 - 5;  // 256 / 32 levels per bin
  static_assert(n == 32, "the bin shift assumes 32 bins");
  std::vector<double> counts[2] = {std::vector<double>(size, 0), std::vector<double>(size, 0)};
  double total[2] = {0, 0};
  for (const auto& e : examples)
    for (int y = 0; y < e.labels.rows; ++y)
      for (int x = 0; x < e.labels.cols; ++x) {
        const int l = e.labels.at<uint8_t>(y, x);
        if (l > 1) continue;
        const cv::Vec3b p = e.map_input.at<cv::Vec3b>(y, x);
        counts[l][((p[0] >> shift) * n + (p[1] >> shift)) * n + (p[2] >> shift)] += 1;
        total[l] += 1;
      }
  if (total[0] == 0 || total[1] == 0) throw std::runtime_error("the labels hold no spear or no background pixels");
  std::vector<double> raw(size);  // before smoothing: which colours were seen at all
  for (int i = 0; i < size; ++i) raw[i] = counts[0][i] + counts[1][i];
  for (auto& c : counts) Smooth(c, {n, n, n});
  std::vector<float> logits(size);
  for (int i = 0; i < size; ++i) {
    double logit = -8;
    if (raw[i] >= 2) {
      const double p1 = (counts[1][i] + 0.05) / total[1], p0 = (counts[0][i] + 0.05) / total[0];
      logit = std::clamp(std::log(p1 / p0), -8.0, 8.0);
    }
    logits[i] = static_cast<float>(std::round(logit * 100) / 100);  // a compact text file
  }
  return logits;
}

// Up to `per_camera` frames per camera of a dataset, evenly spread over the sequence.
void AddDataset(const std::string& dir, int per_camera, int source, std::vector<Example>& examples) {
  const std::vector<uint8_t> classes = ObjectClasses(dir), colour_classes = ObjectClasses(dir, 255);
  std::map<std::string, std::vector<LabelledFrame>> by_camera;
  for (const auto& f : ListLabelledFrames(dir)) by_camera[f.camera_id].push_back(f);
  for (const auto& [id, list] : by_camera) {
    const size_t n = std::min<size_t>(list.size(), static_cast<size_t>(per_camera));
    for (size_t k = 0; k < n; ++k) {
      const auto& f = list[k * list.size() / n];
      const cv::Mat ids = ReadLabelIds(f);
      examples.push_back({BinRgb(ReadFrame(f)), LabelsForMap(ids, &classes), LabelsForMap(ids, &colour_classes),
                          f.encoding, source});
    }
  }
}

void AddImages(const std::string& images, const std::string& masks, config::ColourEncoding encoding, int source,
               std::vector<Example>& examples) {
  for (const auto& image : ListLabelledImages(images, masks)) {
    const cv::Mat labels = ReadMaskForMap(image);
    examples.push_back({BinRgb(ReadImageFrame(image)), labels, labels, encoding, source});
  }
}

// Fits whose working threshold is higher are not taken: the map keeps levels above its threshold
// (a threshold near 255 is one that only saturated colours pass).
constexpr int kMaxThreshold = 240;

struct Fit {
  double score = -1, worst_auc = 0, iou = 0;
  int threshold = 128;
};

// The ridge grid's score of a model over the examples (file comment, step 2).
Fit Score(const config::LearnedModel& model, const std::vector<Example>& examples, int sources) {
  std::vector<Separation> per_source(sources);
  Separation pooled;
  cv::Mat map;
  for (const auto& e : examples) {
    config::MapOptions options;
    options.set_input_encoding(e.encoding);
    ProbabilityMapper mapper(config::LEARNED, options, &model);
    mapper.ComputeRgb(e.map_input, map);
    per_source[e.source].Add(map, e.labels);
    pooled.Add(map, e.labels);
  }
  Fit fit;
  fit.worst_auc = 1;
  for (const auto& s : per_source)
    if (!std::isnan(s.RocAuc())) fit.worst_auc = std::min(fit.worst_auc, s.RocAuc());
  fit.threshold = pooled.BestThreshold();
  fit.iou = pooled.IoU(fit.threshold);
  fit.score = fit.worst_auc + fit.iou;
  return fit;
}

int Run(int argc, char** argv) {
  std::vector<Example> examples;
  std::string output, provenance, images;
  int frames_per_camera = 12, samples = 100000, sources = 0;
  unsigned seed = 1;
  std::string colour = "soil";
  config::ColourEncoding encoding = config::SRGB;
  std::vector<std::pair<std::string, std::string>> inputs;  // kind, value, in order
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) return Usage(a + " needs a value");
    const std::string v = argv[++i];
    if (a == "--dataset" || a == "--images" || a == "--masks" || a == "--encoding") inputs.emplace_back(a, v);
    else if (a == "-o") output = v;
    else if (a == "--frames") frames_per_camera = std::stoi(v);
    else if (a == "--samples") samples = std::stoi(v);
    else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(v));
    else if (a == "--colour" && (v == "soil" || v == "table" || v == "logistic")) colour = v;
    else return Usage("unknown option " + a + " " + v);
  }
  if (inputs.empty() || output.empty()) return Usage("--dataset or --images/--masks, and -o, are required");
  provenance = "camera_train --seed " + std::to_string(seed) + " --colour " + colour;
  for (const auto& [kind, value] : inputs) {
    provenance += " " + kind + " " + value;
    if (kind == "--dataset") {
      AddDataset(value, frames_per_camera, sources++, examples);
    } else if (kind == "--images") {
      if (!images.empty()) return Usage("--images " + images + " has no --masks");
      images = value;
    } else if (kind == "--masks") {
      if (images.empty()) return Usage("--masks " + value + " without --images before it");
      AddImages(images, value, encoding, sources++, examples);
      images.clear();
    } else if (value == "linear" || value == "srgb") {
      encoding = value == "srgb" ? config::SRGB : config::LINEAR;
    } else {
      return Usage("--encoding: '" + value + "' is not linear or srgb");
    }
  }
  if (!images.empty()) return Usage("--images " + images + " has no --masks");
  if (examples.empty()) throw std::runtime_error("no labelled frames in the inputs");

  config::LearnedModel model;
  if (colour == "soil") {
    *model.mutable_soil_table() = SoilTable(examples);
  } else if (colour == "table") {
    for (const float logit : ColourTable(examples)) model.add_colour_logits(logit);
  } else {
    const Eigen::VectorXd w = LogisticWeights(examples, samples, seed);
    for (int i = 0; i < 7; ++i) model.add_colour_weights(w(i));
  }
  model.set_colour_weight(1.0);
  model.set_working_threshold(128);
  model.set_trained_from(provenance);
  Fit best;
  config::LearnedModel best_model = model;
  for (const double colour_weight : {0.5, 0.75, 1.0})
  for (const int d : {2, 3, 4, 6, 8})
    for (const int length : {1, 5, 9, 15})
      for (const double ridge_weight : {0.0, 0.5, 1.0, 2.0}) {
        if (ridge_weight == 0 && (d != 2 || length != 1)) continue;
        model.set_colour_weight(colour_weight);
        model.set_ridge_half_width_px(d);
        model.set_ridge_length_px(length);
        model.set_ridge_weight(ridge_weight);
        const Fit fit = Score(model, examples, sources);
        std::printf("colour %.2f d %d length %2d ridge %.1f: worst AUC %.4f, IoU %.3f at %d\n", colour_weight, d,
                    length, ridge_weight, fit.worst_auc, fit.iou, fit.threshold);
        if (fit.score > best.score && fit.threshold <= kMaxThreshold) {
          best = fit;
          best_model = model;
          best_model.set_working_threshold(static_cast<uint32_t>(fit.threshold));
        }
      }
  std::string text;
  google::protobuf::TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);  // tables on a few long lines: [v, v, ...]
  printer.PrintToString(best_model, &text);
  std::ofstream out(output);
  out << "# LearnedModel (camera_node/learned_model.proto), written by camera_train.\n" << text;
  if (!out) throw std::runtime_error(output + ": cannot write");
  std::printf("%s: colour weight %.2f, ridge d %u length %u weight %.1f, threshold %u, worst AUC %.4f, IoU %.3f\n",
              output.c_str(), best_model.colour_weight(), best_model.ridge_half_width_px(), best_model.ridge_length_px(),
              best_model.ridge_weight(),
              best_model.working_threshold(), best.worst_auc, best.iou);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return asparagus::RunMain("camera_train", [&] { return Run(argc, argv); });
}
