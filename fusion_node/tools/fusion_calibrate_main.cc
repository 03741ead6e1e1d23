// Estimates the paper's empirical constants mu_A (typical arm area), mu_l and sigma_l (mean and
// standard deviation of arm length) from scenes with known truth, and prints them as the
// `hypotheses` lines of a fusion_node config (fusion_node/README.md).
//
//   fusion_calibrate [--scenes N] [--seed S] [--min_height_m H] [--max_height_m H]
//
// Scenes: upright spears rendered from exact ray geometry on the default rig
// (fusion_node/test/ray_scene.h). An arm counts for a spear when the spear's true base lies at its
// near end (the hypothesis gates of the default options); its length is from the base to its far
// end, as the acceptance test measures it.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "fusion_node/hypotheses.h"
#include "fusion_node/test/ray_scene.h"

using namespace asparagus;
using namespace asparagus::fusion;

int main(int argc, char** argv) {
  int scenes = 10;
  uint64_t seed = 1;
  double min_h = 0.08, max_h = 0.30;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--scenes") scenes = std::atoi(argv[i + 1]);
    else if (k == "--seed") seed = std::strtoull(argv[i + 1], nullptr, 10);
    else if (k == "--min_height_m") min_h = std::atof(argv[i + 1]);
    else if (k == "--max_height_m") max_h = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "fusion_calibrate: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const GroundGrid region = testing::DefaultRegion();
  const auto cameras = testing::ArcCameras();
  HypothesisOptions options;
  HypothesisFinder finder(options, region);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(-0.35, 0.35), y(-0.2, 0.25), h(min_h, max_h), r(0.004, 0.009);
  double n = 0, sum_a = 0, sum_l = 0, sum_ll = 0;
  for (int s = 0; s < scenes; ++s) {
    std::vector<testing::Stem> stems;
    while (stems.size() < 12) {
      const Eigen::Vector2d b(x(rng), y(rng));
      bool far = true;
      for (const auto& st : stems) far = far && (st.base.head<2>() - b).norm() >= 0.1;
      if (far) stems.push_back(testing::UprightSpear(b, h(rng), r(rng)));
    }
    const FusionResult result = finder.Find(testing::RenderInstant(cameras, stems, region, s));
    for (const Arm& a : result.arms) {
      if (!a.usable) continue;
      for (const auto& st : stems) {
        const Eigen::Vector2d d = st.base.head<2>() - a.centroid_m;
        const double along = d.dot(a.axis);
        const double across = std::abs(a.axis.x() * d.y() - a.axis.y() * d.x());
        if (across > 0.003 || along < a.near_m - 0.002 || along > a.near_m + 0.02) continue;
        const double l = a.far_m - along;
        n += 1;
        sum_a += a.area_m2;
        sum_l += l;
        sum_ll += l * l;
      }
    }
  }
  if (n < 2) {
    std::fprintf(stderr, "fusion_calibrate: too few arms matched (%g)\n", n);
    return 1;
  }
  const double mu_l = sum_l / n;
  std::printf("# fusion_calibrate: %g arms of upright spears %.2f..%.2f m tall, %d scenes, seed %llu\n",
              n, min_h, max_h, scenes, static_cast<unsigned long long>(seed));
  std::printf("typical_arm_area_m2: %.6g\narm_length_mean_m: %.4g\narm_length_sigma_m: %.4g\n",
              sum_a / n, mu_l, std::sqrt(std::max(0.0, sum_ll / n - mu_l * mu_l)));
  return 0;
}
