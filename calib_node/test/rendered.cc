#include "calib_node/test/rendered.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "calib_node/test/synthetic.h"
#include "common/frame_decode.h"
#include "common/config.h"
#include "common/rig.h"
#include "sim/render.h"
#include "sim/sequence.h"

namespace asparagus::calib::test {

config::CalibFeatureOptions DeployedFeatureOptions() {
  return ParseConfig<config::CalibFeatureOptions>(
      "max_keypoints: 1500 grid_cols: 8 grid_rows: 6 fast_threshold: 5 pyramid_levels: 4",
      "deployed feature options");
}

config::CalibSolveOptions RenderedSolveOptions(const config::Rig& truth) {
  config::CalibSolveOptions o = TestSolveOptions();
  // 8 instants at 5 Hz: 1.4 s, 2.1 m of travel at 1.5 m/s (with 4 the rig frame's yaw and the
  // mean ground are a few tenths of a degree off).
  o.set_instants_per_solve(8);
  // Rendered soil gives ~150 points per instant where the synthetic scenes gave ~400: the knocked
  // camera is re-solved from 3 instants, not 2.
  o.set_recovery_instants(3);
  o.set_average_solves(5);
  // On the farm's soil at 640 x 480 (3 mm pixels, weeds and clods) 57-59 % of the points lie in the
  // 3 mm band of a ground plane.
  o.set_min_ground_fraction(0.5);
  o.set_baseline_m((ToPose(truth.camera(0).t_rig_cam()).translation() -
                    ToPose(truth.camera(2).t_rig_cam()).translation()).norm());
  return o;
}

namespace {

// The keypoints `keep` (indices, in that order) of f, with their descriptors.
CameraFeatures Subset(const CameraFeatures& f, const std::vector<int>& keep) {
  CameraFeatures out = f;
  out.keypoints.clear();
  out.descriptors = cv::Mat(static_cast<int>(keep.size()), 32, CV_8UC1);
  for (size_t r = 0; r < keep.size(); ++r) {
    out.keypoints.push_back(f.keypoints[static_cast<size_t>(keep[r])]);
    f.descriptors.row(keep[r]).copyTo(out.descriptors.row(static_cast<int>(r)));
  }
  return out;
}

// Every camera's features, and per keypoint whether it lies on an object (label image).
struct Full {
  Rendered rendered;
  std::vector<std::vector<std::vector<bool>>> on_object;  // [instant][camera in instant][keypoint]
};

Full RenderAll(const RenderedOptions& o) {
  sim::SimOptions s = sim::PresetOptions(o.preset);
  s.seed = o.seed;
  s.rig.width_px = o.width_px;
  s.rig.height_px = o.height_px;
  // camera_node turns every pixel format into grey before ExtractFeatures; MONO8 renders that grey.
  s.rig.pixel_format = o.bayer ? config::BAYER_RG8 : config::MONO8;
  s.num_frames = static_cast<int64_t>(o.num_instants - 1) * o.frame_step + 1;
  s.motion.speed_mps = o.speed_mps;
  s.motion.knocks = o.knocks;
  s.render.labels = true;
  s.render.threads = 2;
  const sim::Simulation sim = sim::MakeSimulation(s);
  const sim::Renderer renderer(sim.scene, sim.rig, s.render);
  const config::CalibFeatureOptions feature_options = DeployedFeatureOptions();

  Full full;
  Rendered& out = full.rendered;
  out.truth = sim.rig;
  for (int i = 0; i < o.num_instants; ++i) {
    const sim::FrameState& frame = sim.frames[static_cast<size_t>(i) * static_cast<size_t>(o.frame_step)];
    InstantFeatures instant;
    instant.stamp_ns = frame.stamp_ns;
    full.on_object.emplace_back();
    for (int c = 0; c < sim.rig.camera_size(); ++c) {
      const sim::CameraImage image = renderer.Render(frame, c);
      if (o.keep_images) out.images.push_back(image.raw);
      if (image.raw.empty()) continue;
      cv::Mat grey = image.raw;
      if (o.bayer) {
        Frame raw;
        raw.camera_id = sim.rig.camera(c).id();
        raw.pixel_format = config::BAYER_RG8;
        raw.raw = image.raw;
        cv::cvtColor(DecodeRgb(raw), grey, cv::COLOR_RGB2GRAY);
      }
      CameraFeatures f = ExtractFeatures(grey, sim.rig.camera(c).id(), frame.stamp_ns, feature_options);
      std::vector<bool> on_object;
      for (const Keypoint& p : f.keypoints) {
        const int u = std::clamp(static_cast<int>(std::lround(p.x_px)), 0, image.labels.cols - 1);
        const int v = std::clamp(static_cast<int>(std::lround(p.y_px)), 0, image.labels.rows - 1);
        on_object.push_back(image.labels.at<uint16_t>(v, u) != 0);
      }
      full.on_object.back().push_back(std::move(on_object));
      instant.cameras.push_back(std::move(f));
    }
    out.instants.push_back(std::move(instant));
    out.true_T_rig_cam.push_back(frame.T_rig_cam);
    out.time_s.push_back(frame.time_s);
    out.T_field_rig.push_back(frame.T_field_rig);
  }
  return full;
}

}  // namespace

Rendered RenderInstants(const RenderedOptions& o) {
  // Several tests use the same sequence (without knocks) and thin it differently: rendered once
  // per process, which keeps calib_sim_test's run time down.
  static std::map<std::string, Full> cache;
  const std::string key = o.preset + (o.bayer ? "/bayer/" : "/mono/") + std::to_string(o.seed) + "/" + std::to_string(o.width_px) + "x" +
                          std::to_string(o.height_px) + "/" + std::to_string(o.num_instants) + "/" +
                          std::to_string(o.frame_step) + "/" + std::to_string(o.speed_mps);
  const bool cacheable = o.knocks.empty() && !o.keep_images;
  Full uncached;
  if (!cacheable) uncached = RenderAll(o);
  auto it = cache.find(key);
  if (cacheable && it == cache.end()) it = cache.emplace(key, RenderAll(o)).first;
  const Full& full = cacheable ? it->second : uncached;

  Rendered out = full.rendered;
  for (size_t i = 0; i < out.instants.size(); ++i) {
    std::vector<CameraFeatures> kept;
    for (size_t k = 0; k < out.instants[i].cameras.size(); ++k) {
      const CameraFeatures& f = out.instants[i].cameras[k];
      bool silent = false;
      for (int c : o.silent) silent = silent || out.truth.camera(c).id() == f.camera_id;
      if (silent) continue;
      std::vector<int> keep;
      for (int p = 0; p < static_cast<int>(f.keypoints.size()); ++p) {
        if (!o.objects_only || full.on_object[i][k][static_cast<size_t>(p)]) keep.push_back(p);
      }
      if (o.max_keypoints >= 0 && static_cast<int>(keep.size()) > o.max_keypoints) {
        std::stable_sort(keep.begin(), keep.end(), [&](int a, int b) {
          return f.keypoints[static_cast<size_t>(a)].response > f.keypoints[static_cast<size_t>(b)].response;
        });
        keep.resize(static_cast<size_t>(o.max_keypoints));
      }
      kept.push_back(Subset(f, keep));
    }
    out.instants[i].cameras = std::move(kept);
  }
  return out;
}

}  // namespace asparagus::calib::test
