#include "harness/sim_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "camera_node/camera_pipeline.h"
#include "common/rig.h"
#include "fusion_node/tile_sync.h"
#include "sim/render.h"

namespace asparagus::harness {

using fusion::HypothesisFinder;
using fusion::Instant;
using fusion::SyncOptions;
using fusion::TileSynchroniser;

bool Standing(sim::ObjectKind k) { return k == sim::ObjectKind::kUprightSpear || k == sim::ObjectKind::kLeaningSpear; }

namespace {

// Distance from p to the segment a-b (ground plane).
double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

const Hypothesis* Nearest(const FusionResult& r, const Eigen::Vector2d& p, double* distance) {
  const Hypothesis* best = nullptr;
  *distance = 1e9;
  for (const Hypothesis& h : r.hypotheses) {
    const double d = (h.base_rig - p).norm();
    if (d < *distance) *distance = d, best = &h;
  }
  return best;
}

// A standing spear's base within 1 cm of the hypothesis.
bool Explained(const SimFrame& frame, const Hypothesis& h) {
  for (const ObjectView& s : frame.objects)
    if (Standing(s.object->kind) && (s.base_rig.head<2>() - h.base_rig).norm() <= 0.01) return true;
  return false;
}

}  // namespace

bool OnClutter(const SimFrame& frame, const ObjectView& v, const Hypothesis& h) {
  return SegmentDistance(h.base_rig, v.base_rig.head<2>(), v.tip_rig.head<2>()) <= 0.02 && !Explained(frame, h);
}

SimRun RunSimulation(const SimRunOptions& o) {
  if (o.frame_stride < 1) throw std::invalid_argument("RunSimulation: frame_stride must be >= 1");
  sim::SimOptions so = sim::PresetOptions(o.preset);
  so.seed = o.seed;
  so.rig.width_px = o.width_px;
  so.rig.height_px = o.height_px;
  so.rig.num_cameras = o.num_cameras;
  so.num_frames = static_cast<int64_t>(o.num_frames) * o.frame_stride;
  so.motion.speed_mps = o.speed_mps;
  so.render.threads = o.render_threads;
  so.render.labels = o.label_maps;
  SimRun run;
  run.simulation = sim::MakeSimulation(so);
  sim::Simulation& simulation = run.simulation;
  if (o.objects) {
    simulation.scene.objects = *o.objects;
    for (size_t i = 0; i < simulation.scene.objects.size(); ++i)
      simulation.scene.objects[i].id = static_cast<uint16_t>(i + 1);
  }
  const config::Rig& rig = simulation.rig;
  const GroundGrid tile_grid = ToTileGrid(rig.ground_region());
  const int num_cameras = rig.camera_size();
  const sim::Renderer renderer(simulation.scene, rig, so.render);

  std::vector<std::unique_ptr<camera::CameraPipeline>> pipelines;
  for (const auto& [id, pose] : o.warp_T_rig_cam) {
    if (std::none_of(rig.camera().begin(), rig.camera().end(), [&](const auto& c) { return c.id() == id; }))
      throw std::invalid_argument("warp_T_rig_cam: the rig has no camera '" + id + "'");
  }
  for (const auto& c : rig.camera()) {
    CameraCalibration calibration = camera::NominalCalibration(rig, c.id());
    if (const auto it = o.warp_T_rig_cam.find(c.id()); it != o.warp_T_rig_cam.end()) calibration.T_rig_cam = it->second;
    pipelines.push_back(std::make_unique<camera::CameraPipeline>(
        camera::ProbabilityMapper(o.method, config::MapOptions(), o.model),
        camera::GroundWarp::Build(calibration, tile_grid, camera::kMapBinning)));
    run.models.push_back(ToCameraModel(c));
  }
  std::vector<bool> spear_label;
  for (const sim::Object& obj : simulation.scene.objects) {
    if (obj.id >= spear_label.size()) spear_label.resize(obj.id + 1, false);
    spear_label[obj.id] = Standing(obj.kind) || obj.kind == sim::ObjectKind::kLyingSpear;
  }
  cv::Mat label_mask, label_map;
  const size_t num_rendered = (simulation.frames.size() + o.frame_stride - 1) / o.frame_stride;
  if (o.tiles && (o.tiles->size() != num_rendered ||
                  std::any_of(o.tiles->begin(), o.tiles->end(), [&](const auto& t) { return int(t.size()) != num_cameras; })))
    throw std::invalid_argument("RunSimulation: the given tiles are not those of these options (" +
                                std::to_string(o.tiles->size()) + " instants, expected " + std::to_string(num_rendered) + ")");
  for (size_t k = 0; k < simulation.frames.size(); k += static_cast<size_t>(o.frame_stride)) {
    const sim::FrameState& f = simulation.frames[k];
    if (o.tiles) {
      run.rendered.push_back(&f);
      run.tiles.push_back((*o.tiles)[run.tiles.size()]);
      continue;
    }
    std::vector<GroundTile> tiles(num_cameras);
    for (int c = 0; c < num_cameras; ++c) {
      tiles[c].camera_id = rig.camera(c).id();
      if (!f.delivered[c]) continue;
      const sim::CameraImage image = renderer.Render(f, c);
      if (image.raw.empty()) continue;
      Frame frame;
      frame.camera_id = rig.camera(c).id();
      frame.trigger_stamp_ns = f.stamp_ns;
      frame.frame_index = static_cast<uint64_t>(f.index);
      frame.pixel_format = rig.camera(c).pixel_format();
      frame.raw = image.raw;
      GroundTile tile;
      pipelines[c]->Process(frame, &tile);
      if (o.label_maps) {
        label_mask.create(image.labels.size(), CV_8UC1);
        for (int v = 0; v < label_mask.rows; ++v) {
          const uint16_t* in = image.labels.ptr<uint16_t>(v);
          uint8_t* out = label_mask.ptr<uint8_t>(v);
          for (int u = 0; u < label_mask.cols; ++u) out[u] = in[u] < spear_label.size() && spear_label[in[u]] ? 255 : 0;
        }
        const int b = camera::kMapBinning;
        cv::resize(label_mask, label_map, cv::Size(label_mask.cols / b, label_mask.rows / b), 0, 0, cv::INTER_AREA);
        pipelines[c]->warp()->Apply(label_map, tile.probability);
      }
      tiles[c] = std::move(tile);
    }
    run.rendered.push_back(&f);
    run.tiles.push_back(std::move(tiles));
  }
  FuseRun(run, o.hypotheses, o.withheld_cameras);
  return run;
}

void FuseRun(SimRun& run, const HypothesisOptions& ho, const std::vector<int>& withheld) {
  const config::Rig& rig = run.simulation.rig;
  const GroundGrid region = ToGroundGrid(rig.ground_region());
  const int num_cameras = rig.camera_size();
  // The synchroniser's defaults (REALTIME, a 20 ms wait, 8 instants held).
  const SyncOptions sync = fusion::ToSyncOptions(config::FusionNodeConfig(), rig);
  TileSynchroniser synchroniser(sync);
  run.tile_threshold = 0;
  for (const auto& instant : run.tiles) {
    for (const GroundTile& t : instant) {
      if (!t.probability.empty() && run.tile_threshold == 0) run.tile_threshold = t.working_threshold;
    }
  }
  HypothesisFinder finder(ho, region);
  run.frames.clear();
  for (size_t k = 0; k < run.rendered.size(); ++k) {
    const sim::FrameState& f = *run.rendered[k];
    std::vector<bool> delivered(num_cameras, false);
    std::vector<Instant> ready;
    for (int c = 0; c < num_cameras; ++c) {
      const GroundTile& t = run.tiles[k][c];
      if (t.probability.empty() || std::find(withheld.begin(), withheld.end(), c) != withheld.end()) continue;
      delivered[c] = true;
      for (Instant& i : synchroniser.Add(t, f.stamp_ns + 1'000'000 * (c + 1))) ready.push_back(std::move(i));
    }
    // The wait of this instant runs out (degraded when a camera is missing).
    for (Instant& i : synchroniser.Poll(f.stamp_ns + 2 * FromSeconds(sync.config.sync_wait_s()))) ready.push_back(std::move(i));
    for (const Instant& instant : ready) {
      if (instant.stamp_ns != f.stamp_ns)
        throw std::logic_error("FuseRun: an instant other than the current frame's came out");
      SimFrame out;
      out.index = f.index;
      out.result = finder.Find(instant);
      const Pose3 T_rig_field = f.T_field_rig.inverse();
      for (const sim::Object& obj : run.simulation.scene.objects) {
        ObjectView v;
        v.object = &obj;
        v.base_rig = T_rig_field * obj.base_field;
        v.tip_rig = T_rig_field * obj.tip_field;
        if (!region.Contains(v.base_rig.head<2>())) continue;
        v.base_seen.assign(num_cameras, false);
        v.arms_inside_region = true;
        for (int c = 0; c < num_cameras; ++c) {
          if (!delivered[c]) continue;
          const auto px = run.models[c].Project(f.T_rig_cam[c].inverse() * v.base_rig);
          if (!px || !run.models[c].InImage(*px)) continue;
          v.base_seen[c] = true;
          ++v.cameras_seeing;
          // Where the ray from the camera through the tip meets the ground: the arm's far end.
          const Eigen::Vector3d cam = f.T_rig_cam[c].translation();
          if (v.tip_rig.z() >= cam.z() - 1e-3) {
            v.arms_inside_region = false;
            continue;
          }
          const Eigen::Vector3d far = cam + (v.tip_rig - cam) * (cam.z() / (cam.z() - v.tip_rig.z()));
          v.arms_inside_region = v.arms_inside_region && region.Contains(far.head<2>());
        }
        out.objects.push_back(v);
      }
      run.frames.push_back(std::move(out));
    }
  }
  run.degraded_instants = synchroniser.counters().instants_degraded;
}

bool Counted(const SimRun& run, const ObjectView& v, const EvaluateOptions& eo) {
  const GroundGrid region = ToGroundGrid(run.simulation.rig.ground_region());
  const double x0 = region.origin_x_m + eo.edge_margin_m, y0 = region.origin_y_m + eo.edge_margin_m;
  const double x1 = region.origin_x_m + (region.width_px - 1) * region.resolution_m_per_px - eo.edge_margin_m;
  const double y1 = region.origin_y_m + (region.height_px - 1) * region.resolution_m_per_px - eo.edge_margin_m;
  const double x = v.base_rig.x(), y = v.base_rig.y();
  return Standing(v.object->kind) && v.cameras_seeing >= 2 && v.object->height_m >= eo.min_height_m && x >= x0 &&
         x <= x1 && y >= y0 && y <= y1;
}

Figures Evaluate(const SimRun& run, const EvaluateOptions& eo) {
  Figures f;
  double base2 = 0, height2 = 0, stem2 = 0;
  int base_n = 0;
  // The scene does not move: which spears have another standing spear's base within
  // kCloseSpearM is known once for the run (by index in the scene).
  const std::vector<sim::Object>& objects = run.simulation.scene.objects;
  std::vector<bool> close(objects.size(), false);
  for (size_t i = 0; i < objects.size(); ++i) {
    for (size_t j = i + 1; j < objects.size(); ++j) {
      if (Standing(objects[i].kind) && Standing(objects[j].kind) &&
          (objects[i].base_field - objects[j].base_field).norm() < kCloseSpearM) {
        close[i] = close[j] = true;
      }
    }
  }
  for (const SimFrame& frame : run.frames) {
    const FusionResult& r = frame.result;
    for (const ObjectView& v : frame.objects) {
      const sim::Object& obj = *v.object;
      const Eigen::Vector2d base = v.base_rig.head<2>();
      if (Standing(obj.kind)) {
        if (!Counted(run, v, eo)) continue;
        double d;
        const Hypothesis* h = Nearest(r, base, &d);
        const bool upright = obj.kind == sim::ObjectKind::kUprightSpear;
        (upright ? f.upright_cases : f.leaning_cases) += 1;
        if (d <= 0.002) (upright ? f.upright_within_2mm : f.leaning_within_2mm) += 1;
        if (obj.clump_id != 0) {
          ++f.clump_cases;
          f.clump_within_2mm += d <= 0.002;
          f.clump_within_5mm += d <= 0.005;
        }
        if (upright && close[&obj - objects.data()]) {
          ++f.upright_close_cases;
          f.upright_close_within_2mm += d <= 0.002;
        }
        if (d > 0.005) continue;
        (upright ? f.upright_within_5mm : f.leaning_within_5mm) += 1;
        if (upright) {
          base2 += d * d;
          ++base_n;
        }
        if (!v.arms_inside_region) continue;
        if (upright) {
          height2 += (h->height_m - obj.height_m) * (h->height_m - obj.height_m);
          ++f.height_cases;
        } else {
          stem2 += (h->stem_length_m - obj.length_m) * (h->stem_length_m - obj.length_m);
          ++f.stem_length_cases;
        }
        continue;
      }
      ++f.clutter_cases;
      f.clutter_with_hypothesis +=
          std::any_of(r.hypotheses.begin(), r.hypotheses.end(), [&](const Hypothesis& h) { return OnClutter(frame, v, h); });
    }
    for (const Hypothesis& h : r.hypotheses) {
      ++f.hypotheses;
      f.false_hypotheses += !Explained(frame, h);
    }
  }
  f.upright_base_rmse_m = base_n ? std::sqrt(base2 / base_n) : 0;
  f.height_rmse_m = f.height_cases ? std::sqrt(height2 / f.height_cases) : 0;
  f.stem_length_rmse_m = f.stem_length_cases ? std::sqrt(stem2 / f.stem_length_cases) : 0;
  return f;
}

Figures Pool(const std::vector<Figures>& runs) {
  Figures p;
  double base_se = 0, height_se = 0, stem_se = 0;
  for (const Figures& f : runs) {
    p.upright_cases += f.upright_cases;
    p.upright_within_2mm += f.upright_within_2mm;
    p.upright_within_5mm += f.upright_within_5mm;
    p.upright_close_cases += f.upright_close_cases;
    p.upright_close_within_2mm += f.upright_close_within_2mm;
    base_se += f.upright_base_rmse_m * f.upright_base_rmse_m * f.upright_within_5mm;
    p.height_cases += f.height_cases;
    height_se += f.height_rmse_m * f.height_rmse_m * f.height_cases;
    p.leaning_cases += f.leaning_cases;
    p.leaning_within_2mm += f.leaning_within_2mm;
    p.leaning_within_5mm += f.leaning_within_5mm;
    p.stem_length_cases += f.stem_length_cases;
    p.clump_cases += f.clump_cases;
    p.clump_within_2mm += f.clump_within_2mm;
    p.clump_within_5mm += f.clump_within_5mm;
    stem_se += f.stem_length_rmse_m * f.stem_length_rmse_m * f.stem_length_cases;
    p.clutter_cases += f.clutter_cases;
    p.clutter_with_hypothesis += f.clutter_with_hypothesis;
    p.false_hypotheses += f.false_hypotheses;
    p.hypotheses += f.hypotheses;
  }
  auto rmse = [](double se, int n) { return n > 0 ? std::sqrt(se / n) : 0.0; };
  p.upright_base_rmse_m = rmse(base_se, p.upright_within_5mm);
  p.height_rmse_m = rmse(height_se, p.height_cases);
  p.stem_length_rmse_m = rmse(stem_se, p.stem_length_cases);
  return p;
}

std::string Figures::Summary() const {
  char s[1024];
  std::snprintf(s, sizeof s,
                "upright seen by >=2 cameras: %d object-frames, within 2 mm %d (%.1f%%), within 5 mm %d "
                "(%.1f%%) (another spear within %.0f cm: %d, within 2 mm %d), base RMSE %.2f mm; "
                "height RMSE %.2f mm (%d); leaning: %d, within 2 mm %d (%.1f%%), 5 mm %d (%.1f%%), stem "
                "length RMSE %.2f mm (%d); in clumps: %d, within 2 mm %d, 5 mm %d; clutter: %d object-frames, with a hypothesis %d (%.2f%%); "
                "hypotheses %d, > 1 cm from any standing spear %d",
                upright_cases, upright_within_2mm, 100.0 * UprightRate(), upright_within_5mm,
                upright_cases ? 100.0 * upright_within_5mm / upright_cases : 0.0, kCloseSpearM * 100,
                upright_close_cases, upright_close_within_2mm, upright_base_rmse_m * 1e3, height_rmse_m * 1e3,
                height_cases, leaning_cases, leaning_within_2mm,
                leaning_cases ? 100.0 * leaning_within_2mm / leaning_cases : 0.0, leaning_within_5mm,
                leaning_cases ? 100.0 * leaning_within_5mm / leaning_cases : 0.0, stem_length_rmse_m * 1e3,
                stem_length_cases, clump_cases, clump_within_2mm, clump_within_5mm, clutter_cases, clutter_with_hypothesis, 100.0 * ClutterRate(), hypotheses,
                false_hypotheses);
  return s;
}

std::vector<int> HypothesesAtClump(const SimRun& run, uint32_t clump_id, double radius_m) {
  std::vector<int> counts;
  for (const SimFrame& frame : run.frames) {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    int n = 0, total = 0;
    bool seen = true;
    for (const sim::Object& obj : run.simulation.scene.objects) total += obj.clump_id == clump_id;
    for (const ObjectView& v : frame.objects) {
      if (v.object->clump_id != clump_id) continue;
      centre += v.base_rig.head<2>();
      ++n;
      seen = seen && v.cameras_seeing >= 2;
    }
    if (n == 0 || n != total || !seen) continue;
    centre /= n;
    int k = 0;
    for (const Hypothesis& h : frame.result.hypotheses) k += (h.base_rig - centre).norm() <= radius_m;
    counts.push_back(k);
  }
  return counts;
}

}  // namespace asparagus::harness
