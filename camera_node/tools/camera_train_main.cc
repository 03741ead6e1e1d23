// camera_train: fits the LEARNED map's model (camera_node/learned_model.proto) to the label
// images of simulator datasets (sim/README.md; render them with sim_render --labels).
//
//   camera_train --dataset DIR [--dataset DIR ...] -o model.pbtxt [--frames N] [--samples N]
//                [--seed N] [--colour table|logistic]
//
// 1. Colour: a logistic regression on the chromaticity features of learned_model.proto, fitted by
//    Newton's method (class-balanced, small L2) to up to --samples binned pixels per class drawn
//    (seeded) from up to --frames labelled frames per camera and dataset.
//    Or (--colour table, the default) a colour table: class-conditional histograms of all
//    labelled binned pixels on the model's 32^3 RGB grid, smoothed by one [1 2 1] pass per axis,
//    logit = log(p(colour | spear) / p(colour | background)) (class-balanced), clamped to
//    [-8, 8]; colours seen fewer than twice count as background (-8).
// 2. Shape: the ridge half width and length and the ridge weight are chosen on a grid by the
//    best IoU over the same frames; the working threshold is the IoU-optimal one.
// Deterministic for given datasets and seed.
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

#include "camera_node/decode.h"
#include "camera_node/probability_map.h"
#include "camera_node/tools/evaluation.h"

namespace {

using namespace asparagus;
using namespace asparagus::camera;

struct Example {
  cv::Mat map_input;  // binned RGB
  cv::Mat labels;     // binned labels
  Frame frame;
};

int Usage(const std::string& problem) {
  std::fprintf(stderr,
               "camera_train: %s\nusage: camera_train --dataset DIR [--dataset DIR ...] -o "
               "model.pbtxt [--frames N] [--samples N] [--seed N] [--colour table|logistic]\n",
               problem.c_str());
  return 1;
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
  // Smooth: one [1 2 1] / 4 pass along each axis (edges repeat).
  for (auto& c : counts) {
    for (const int stride : {n * n, n, 1}) {
      std::vector<double> out(size);
      for (int i = 0; i < size; ++i) {
        const int k = (i / stride) % n;
        const double lo = c[k > 0 ? i - stride : i], hi = c[k < n - 1 ? i + stride : i];
        out[i] = 0.25 * lo + 0.5 * c[i] + 0.25 * hi;
      }
      c.swap(out);
    }
  }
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

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> datasets;
  std::string output;
  int frames_per_camera = 12, samples = 100000;
  unsigned seed = 1;
  bool table = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(a + " needs a value");
    const std::string v = argv[++i];
    if (a == "--dataset") datasets.push_back(v);
    else if (a == "-o") output = v;
    else if (a == "--frames") frames_per_camera = std::stoi(v);
    else if (a == "--samples") samples = std::stoi(v);
    else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(v));
    else if (a == "--colour" && (v == "table" || v == "logistic")) table = v == "table";
    else return Usage("unknown option " + a);
  }
  if (datasets.empty() || output.empty()) return Usage("--dataset and -o are required");
  try {
    std::vector<Example> examples;
    std::string provenance = "camera_train --seed " + std::to_string(seed);
    for (const auto& dir : datasets) {
      provenance += " --dataset " + dir;
      const auto frames = ListLabelledFrames(dir);
      const std::vector<uint8_t> classes = ObjectClasses(dir);
      // Up to frames_per_camera per camera, evenly spread over the sequence.
      std::map<std::string, std::vector<LabelledFrame>> by_camera;
      for (const auto& f : frames) by_camera[f.camera_id].push_back(f);
      for (const auto& [id, list] : by_camera) {
        const size_t n = std::min<size_t>(list.size(), static_cast<size_t>(frames_per_camera));
        for (size_t k = 0; k < n; ++k) {
          const auto& f = list[k * list.size() / n];
          Example e;
          e.frame = ReadFrame(f);
          e.map_input = BinRgb(e.frame);
          e.labels = LabelsForMap(ReadLabelIds(f), &classes);
          examples.push_back(std::move(e));
        }
      }
    }
    if (examples.empty()) throw std::runtime_error("no labelled frames in the datasets");

    config::LearnedModel model;
    if (table) {
      provenance += " --colour table";
      for (const float logit : ColourTable(examples)) model.add_colour_logits(logit);
    } else {
      provenance += " --colour logistic";
      const Eigen::VectorXd w = LogisticWeights(examples, samples, seed);
      for (int i = 0; i < 7; ++i) model.add_colour_weights(w(i));
    }
    model.set_colour_weight(1.0);
    model.set_working_threshold(128);
    model.set_trained_from(provenance);
    double best_iou = -1;
    config::LearnedModel best = model;
    for (const int d : {2, 3, 4, 6, 8})
      for (const int length : {1, 5, 9, 15})
        for (const double ridge_weight : {0.0, 0.5, 1.0, 2.0}) {
          if (ridge_weight == 0 && (d != 2 || length != 1)) continue;
          model.set_ridge_half_width_px(d);
          model.set_ridge_length_px(length);
          model.set_ridge_weight(ridge_weight);
          ProbabilityMapper mapper(config::LEARNED, config::MapOptions(), &model);
          Separation s;
          cv::Mat map;
          for (const auto& e : examples) {
            mapper.ComputeRgb(e.map_input, map);
            s.Add(map, e.labels);
          }
          const int t = s.BestThreshold();
          std::printf("d %d length %2d ridge %.1f: AUC %.4f, IoU %.3f at %d\n", d, length,
                      ridge_weight, s.RocAuc(), s.IoU(t), t);
          if (s.IoU(t) > best_iou) {
            best_iou = s.IoU(t);
            best = model;
            best.set_working_threshold(static_cast<uint32_t>(t));
          }
        }
    std::string text;
    google::protobuf::TextFormat::PrintToString(best, &text);
    std::ofstream out(output);
    out << "# LearnedModel (camera_node/learned_model.proto), written by camera_train.\n" << text;
    if (!out) throw std::runtime_error(output + ": cannot write");
    std::printf("%s: ridge d %u length %u weight %.1f, threshold %u, IoU %.3f\n", output.c_str(),
                best.ridge_half_width_px(), best.ridge_length_px(), best.ridge_weight(),
                best.working_threshold(), best_iou);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "camera_train: %s\n", e.what());
    return 1;
  }
  return 0;
}
