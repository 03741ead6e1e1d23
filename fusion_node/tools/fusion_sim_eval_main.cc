// The "Done when" figures on a simulated sequence, end to end through camera_node's
// pipeline (harness/sim_run.h), with the deployed hypothesis parameters. Options: kUsage.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "calib_node/calibration.pb.h"
#include "common/command_line.h"
#include "common/config.h"
#include "common/rig.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "harness/sim_run.h"

using namespace asparagus;
using namespace asparagus::fusion;

namespace {

// --help prints it; a bad option exits 2 naming it.
constexpr char kUsage[] =
    "usage: fusion_sim_eval [--preset lab|farm] [--seed S] [--frames N] [--resolution WxH] [--cameras N]\n"
    "                       [--method LEARNED|CHROMA|LABELS] [--withhold CAMERA_INDEX] [--speed MPS] [--stride K]\n"
    "                       [--config fusion_node.pbtxt] [--model learned.pbtxt] [--seeds FIRST-LAST]\n"
    "                       [--verbose 1-9] [--dump DIR] [--calibration FILE] [--tile-cache DIR]\n"
    "Renders a simulated sequence, maps it with camera_node's pipeline, fuses it with the deployed\n"
    "hypothesis options (or --config's) and prints the figures against the simulator's truth.\n"
    "  --verbose  1 every arm; 2-6 misses and clutter, and 3 each camera's height, 4 each found\n"
    "             spear's lines' miss of its base, 5 the arms along each miss and clutter hypothesis,\n"
    "             6 the base error of each core upright spear found within 5 mm (BASE frame obj dx_mm\n"
    "             dy_mm x_m y_m height_m arms cameras_seeing); 7 a GAP line per hypothesis: its nearest\n"
    "             standing spear (mm), whether it is on clutter, its height, stem length and lower-bound\n"
    "             flag, and per arm how far its base lies past the arm's near end (past, mm); 8 a STEM line per leaning spear found within 5 mm: its\n"
    "             true and measured stem length and the sigma the tracker weighs it by; 9 a LEN line\n"
    "             per standing spear found within 5 mm, in every frame (the tracker's samples): true and\n"
    "             measured stem length, sigma, lower bound, and per arm its height, flags, far end and\n"
    "             how far that falls short of the true apex's shadow along the arm (short_mm)\n"
    "  --method LABELS  fuses the renderer's label image (every spear 255) in place of camera_node's\n"
    "             map: what fusion reaches with a perfect map\n"
    "  --seeds    runs every seed of the range and prints each one's core figures and the pooled ones\n"
    "  --calibration FILE  (calib_node's state file) makes camera_node warp with its camera poses\n"
    "             instead of the true ones\n"
    "  --dump DIR writes every tile as DIR/<frame>_<camera>_<origin x>_<origin y>.png\n"
    "  --tile-cache DIR  keeps each run's tiles in DIR (one file per preset, seed, cameras, resolution,\n"
    "             frames, stride, speed, map, model and calibration file) and fuses those of a file already\n"
    "             there instead of rendering again: for measuring fusion changes. Nothing checks that\n"
    "             the simulator, camera_node or the model and calibration files (known by path) are\n"
    "             those that wrote the file; empty DIR when any changes.\n";

// --tile-cache: a run's tiles in one binary file, the probability maps as PNG. Every field is
// written and read through the same type (decltype), and every length is checked against the
// bytes left in the file before anything is allocated.
const std::string kTileFileMagic = "asparagus-perception tiles 2";

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}
void PutBytes(std::ostream& out, const std::string& s) {
  Put(out, static_cast<uint64_t>(s.size()));
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
}

class TileFileReader {
 public:
  TileFileReader(std::ifstream& in, const std::string& path) : in_(in), path_(path) {
    in_.seekg(0, std::ios::end);
    left_ = static_cast<uint64_t>(in_.tellg());
    in_.seekg(0);
  }
  template <typename T>
  void Get(T* v) {
    Need(sizeof *v);
    in_.read(reinterpret_cast<char*>(v), sizeof *v);
  }
  std::string GetBytes() {
    uint64_t n = 0;
    Get(&n);
    Need(n);
    std::string s(n, '\0');
    in_.read(s.data(), static_cast<std::streamsize>(n));
    return s;
  }
  // A count of items each at least `item_bytes` long.
  uint64_t GetCount(uint64_t item_bytes) {
    uint64_t n = 0;
    Get(&n);
    if (n > left_ / item_bytes) Fail("a count larger than the file");
    return n;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error("--tile-cache: " + path_ + ": " + what + " (not a tile file of this version: delete it)");
  }

 private:
  void Need(uint64_t n) {
    if (n > left_ || !in_) Fail("truncated");
    left_ -= n;
  }
  std::ifstream& in_;
  std::string path_;
  uint64_t left_ = 0;
};

void WriteTiles(const std::string& path, const std::string& key, const std::vector<std::vector<GroundTile>>& tiles) {
  const std::string partial = path + ".partial." + std::to_string(getpid());
  try {
    std::ofstream out(partial, std::ios::binary);
    PutBytes(out, kTileFileMagic);
    PutBytes(out, key);
    Put(out, static_cast<uint64_t>(tiles.size()));
    for (const auto& instant : tiles) {
      Put(out, static_cast<uint64_t>(instant.size()));
      for (const GroundTile& t : instant) {
        PutBytes(out, t.camera_id);
        Put(out, t.trigger_stamp_ns);
        Put(out, t.calibration_version);
        Put(out, t.grid.origin_x_m), Put(out, t.grid.origin_y_m), Put(out, t.grid.resolution_m_per_px);
        Put(out, t.grid.width_px), Put(out, t.grid.height_px);
        for (int i = 0; i < 3; ++i) Put(out, t.camera_position_rig[i]);
        std::vector<uint8_t> png;
        if (!t.probability.empty() && !cv::imencode(".png", t.probability, png))
          throw std::runtime_error("--tile-cache: cannot encode a tile");
        PutBytes(out, std::string(png.begin(), png.end()));
        Put(out, static_cast<uint64_t>(t.footprint.spans.size()));
        for (const PixelSpan& s : t.footprint.spans) Put(out, s.v), Put(out, s.begin), Put(out, s.end);
        Put(out, t.working_threshold);
      }
    }
    out.close();
    if (out.fail()) throw std::runtime_error("--tile-cache: cannot write " + partial);
    if (std::rename(partial.c_str(), path.c_str()) != 0) throw std::runtime_error("--tile-cache: cannot rename " + partial);
  } catch (...) {
    std::remove(partial.c_str());
    throw;
  }
}

// False when there is no such file; throws when it is not one of `key`'s.
bool ReadTiles(const std::string& path, const std::string& key, std::vector<std::vector<GroundTile>>* tiles) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  TileFileReader r(in, path);
  if (r.GetBytes() != kTileFileMagic) r.Fail("no tile file header");
  if (r.GetBytes() != key) r.Fail("the tiles of another run");
  tiles->resize(r.GetCount(sizeof(uint64_t)));
  for (auto& instant : *tiles) {
    instant.resize(r.GetCount(sizeof(uint64_t)));
    for (GroundTile& t : instant) {
      t.camera_id = r.GetBytes();
      r.Get(&t.trigger_stamp_ns);
      r.Get(&t.calibration_version);
      r.Get(&t.grid.origin_x_m), r.Get(&t.grid.origin_y_m), r.Get(&t.grid.resolution_m_per_px);
      r.Get(&t.grid.width_px), r.Get(&t.grid.height_px);
      for (int i = 0; i < 3; ++i) r.Get(&t.camera_position_rig[i]);
      const std::string png = r.GetBytes();
      if (!png.empty()) {
        t.probability = cv::imdecode(std::vector<uint8_t>(png.begin(), png.end()), cv::IMREAD_UNCHANGED);
        if (t.probability.empty()) r.Fail("a tile that does not decode");
      }
      t.footprint.spans.resize(r.GetCount(3 * sizeof(uint16_t)));
      for (PixelSpan& s : t.footprint.spans) r.Get(&s.v), r.Get(&s.begin), r.Get(&s.end);
      r.Get(&t.working_threshold);
    }
  }
  return true;
}

// RunSimulation, with the tiles from `cache_dir` when a run of the same simulation options
// (`sim_key`, all but the seed) left them there; otherwise it leaves them.
harness::SimRun RunWithTileCache(harness::SimRunOptions o, const std::string& cache_dir, const std::string& sim_key) {
  if (cache_dir.empty()) return harness::RunSimulation(o);
  // The key's hash tells runs of other maps, models or calibrations apart; the key in the file
  // tells a collision.
  char hash[32];
  std::snprintf(hash, sizeof hash, "%016zx", std::hash<std::string>{}(sim_key));
  const std::string path = cache_dir + "/" + o.preset + "_" + std::to_string(o.seed) + "_" + std::to_string(o.width_px) +
                           "x" + std::to_string(o.height_px) + "_" + std::to_string(o.num_frames) + "_" +
                           std::to_string(o.frame_stride) + "_" + hash + ".tiles";
  const std::string run_key = sim_key + " seed " + std::to_string(o.seed);
  std::vector<std::vector<GroundTile>> tiles;
  if (ReadTiles(path, run_key, &tiles)) {
    o.tiles = &tiles;
    return harness::RunSimulation(o);
  }
  harness::SimRun run = harness::RunSimulation(o);
  WriteTiles(path, run_key, run.tiles);
  return run;
}

// The command line; UsageError naming a bad option.
struct EvalArgs {
  harness::SimRunOptions o;
  std::string config_path = ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt";
  std::string model_path = ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_sim.pbtxt";
  std::string dump_dir, cache_dir, calibration_path;
  int verbose = 0;
  int first_seed = -1, last_seed = -1;
};

const CommandSpec kSpec{{"--preset", "--seed", "--frames", "--stride", "--speed", "--resolution", "--method",
                         "--withhold", "--config", "--model", "--verbose", "--dump", "--tile-cache", "--calibration",
                         "--seeds", "--cameras"}};

// --method: the map's method, or the simulator's labels.
void ParseMethod(const std::string& v, harness::SimRunOptions* o) {
  if (v == "LEARNED") o->method = config::LEARNED;
  else if (v == "CHROMA") o->method = config::CHROMA;
  else if (v == "LABELS") o->label_maps = true;
  else throw UsageError("--method needs LEARNED, CHROMA or LABELS, got '" + v + "'");
}

EvalArgs ParseArgs(const CommandLine& c) {
  EvalArgs a;
  harness::SimRunOptions& o = a.o;
  o.preset = c.Text("--preset", o.preset);
  o.seed = static_cast<uint64_t>(c.Integer("--seed", static_cast<long>(o.seed)));
  o.num_frames = static_cast<int>(c.Integer("--frames", o.num_frames));
  o.frame_stride = static_cast<int>(c.Integer("--stride", o.frame_stride));
  o.speed_mps = c.Number("--speed", o.speed_mps);
  o.num_cameras = static_cast<int>(c.Integer("--cameras", o.num_cameras, 1));
  const std::string resolution = c.Text("--resolution");
  if (!resolution.empty() && std::sscanf(resolution.c_str(), "%dx%d", &o.width_px, &o.height_px) != 2)
    throw UsageError("--resolution needs WxH, got '" + resolution + "'");
  if (c.Has("--method")) ParseMethod(c.Text("--method"), &o);
  for (const std::string& v : c.All("--withhold")) {
    o.withheld_cameras.push_back(static_cast<int>(CommandLine::ParseInteger("--withhold", v)));
  }
  a.config_path = c.Text("--config", a.config_path);
  a.model_path = c.Text("--model", a.model_path);
  a.verbose = static_cast<int>(c.Integer("--verbose", a.verbose));
  a.dump_dir = c.Text("--dump");
  a.cache_dir = c.Text("--tile-cache");
  a.calibration_path = c.Text("--calibration");
  const std::string seeds = c.Text("--seeds");
  if (!seeds.empty() && (std::sscanf(seeds.c_str(), "%d-%d", &a.first_seed, &a.last_seed) != 2 || a.first_seed < 0 ||
                         a.last_seed < a.first_seed))
    throw UsageError("--seeds needs FIRST-LAST, got '" + seeds + "'");
  if (!a.cache_dir.empty() && !std::filesystem::is_directory(a.cache_dir))
    throw UsageError("--tile-cache: " + a.cache_dir + " is not a directory");
  return a;
}

void PrintArm(const Arm& a, const char* extra) {
  std::printf("  ARM cam%d%s cut %d merged %d split %d near %.3f far %.3f area %.5f ecc %.3f score %.2f w %.4f sol %.2f ray %.3f\n",
              a.camera, extra, a.truncated, a.end_merged, a.split_from, a.near_m, a.far_m, a.area_m2, a.eccentricity, a.score,
              a.width_m, a.solidity, a.ray_angle_rad);
}

// --verbose 2-6: each hypothesis on clutter object `v` (and with 5, its arms and the spears near it).
void PrintClutter(const harness::SimFrame& fr, const harness::ObjectView& v, int verbose) {
  const auto kind = v.object->kind;
  for (const fusion::Hypothesis& h : fr.result.hypotheses) {
    if (!harness::OnClutter(fr, v, h)) continue;
    std::printf("CLUTTER frame %lld obj %d %s at (%.3f %.3f): hypothesis (%.3f %.3f) h %.3f cams %zu\n",
                static_cast<long long>(fr.index), v.object->id, sim::Name(kind), v.base_rig.x(), v.base_rig.y(),
                h.base_rig.x(), h.base_rig.y(), h.height_m, h.camera_ids.size());
    if (verbose != 5) continue;
    for (const harness::ObjectView& s : fr.objects) {
      const double d = (s.base_rig.head<2>() - h.base_rig).norm();
      if (harness::Standing(s.object->kind) && d < 0.05)
        std::printf("  NEAR obj %d %s base (%.3f %.3f) h %.3f, %.1f mm away\n", s.object->id,
                    sim::Name(s.object->kind), s.base_rig.x(), s.base_rig.y(), s.object->height_m, d * 1e3);
    }
    for (int ai : h.arms) {  // where the hypothesis sits on each arm: past its near end, off its line
      const Arm& a = fr.result.arms[ai];
      const Eigen::Vector2d d = h.base_rig - a.centroid_m;
      char where[96];
      std::snprintf(where, sizeof where, " base_past_near_mm %.1f off_mm %.2f", (d.dot(a.axis) - a.near_m) * 1e3,
                    (a.axis.x() * d.y() - a.axis.y() * d.x()) * 1e3);
      PrintArm(a, where);
    }
  }
}

// --verbose 2-9: what became of standing spear `v` seen by two cameras or more.
void PrintStanding(const harness::SimRun& run, const harness::SimFrame& fr, const harness::ObjectView& v, int verbose) {
  double best = 1e9;
  const fusion::Hypothesis* bh = nullptr;
  for (const fusion::Hypothesis& h : fr.result.hypotheses)
    if ((h.base_rig - v.base_rig.head<2>()).norm() < best) best = (h.base_rig - v.base_rig.head<2>()).norm(), bh = &h;
  if (bh && best < 0.01 && verbose == 4 && harness::Counted(run, v, harness::kCore) && v.object->kind == sim::ObjectKind::kUprightSpear) {
    for (int ai : bh->arms) {  // each line's own miss of the true base
      const Arm& a = fr.result.arms[ai];
      const Eigen::Vector2d d = v.base_rig.head<2>() - a.centroid_m;
      std::printf("LINE h %.3f cam%d cut %d len %.3f w %.4f offset_mm %.2f ray %.3f base_err_mm %.2f n %zu at %.3f %.3f\n", v.object->height_m,
                  a.camera, a.truncated, a.far_m - a.near_m, a.width_m, (a.axis.x() * d.y() - a.axis.y() * d.x()) * 1e3,
                  a.ray_angle_rad, best * 1e3, bh->arms.size(), v.base_rig.x(), v.base_rig.y());
    }
  }
  if (bh && best < 0.005 && v.arms_inside_region && verbose == 3) {
    std::printf("H %s true %.4f got %.4f sigma %.4f:", sim::Name(v.object->kind), v.object->height_m, bh->height_m,
                std::sqrt(bh->height_variance_m2));
    for (int ai : bh->arms) {
      const Arm& a = fr.result.arms[ai];
      const double l = a.far_m - (bh->base_rig - a.centroid_m).dot(a.axis);
      const double d = (bh->base_rig - a.camera_rig.head<2>()).norm(), z = a.camera_rig.z();
      std::printf(" cam%d %.4f%s", a.camera, l * z / (d + l), a.truncated ? "(cut)" : "");
    }
    std::printf("\n");
  }
  if (bh && best < 0.005 && v.arms_inside_region && std::abs(bh->height_m - v.object->height_m) > 0.01)
    std::printf("HEIGHT frame %lld obj %d %s h %.3f got %.3f var %.2e cams %zu\n", static_cast<long long>(fr.index), v.object->id,
                sim::Name(v.object->kind), v.object->height_m, bh->height_m, bh->height_variance_m2, bh->camera_ids.size());
  if (bh && best < 0.005 && verbose == 8 && v.object->kind == sim::ObjectKind::kLeaningSpear)
    std::printf("STEM frame %lld obj %d base_err_mm %.2f len %.4f got %.4f sigma %.4f h %.4f arms %zu lb %d\n", static_cast<long long>(fr.index), v.object->id, best * 1e3,
                v.object->length_m, bh->stem_length_m, std::sqrt(bh->stem_length_variance_m2), bh->height_m, bh->arms.size(), bh->stem_length_is_lower_bound);
  if (bh && best < 0.005 && verbose == 9) {
    std::printf("LEN frame %lld obj %d %s x %.3f y %.3f len %.4f got %.4f sigma %.4f lb %d inside %d:", static_cast<long long>(fr.index),
                v.object->id, sim::Name(v.object->kind), v.base_rig.x(), v.base_rig.y(), v.object->length_m, bh->stem_length_m,
                std::sqrt(bh->stem_length_variance_m2), bh->stem_length_is_lower_bound, v.arms_inside_region);
    for (int ai : bh->arms) {
      const Arm& a = fr.result.arms[ai];
      const double l = a.far_m - (bh->base_rig - a.centroid_m).dot(a.axis);
      const double d = (bh->base_rig - a.camera_rig.head<2>()).norm(), z = a.camera_rig.z();
      const Eigen::Vector3d cam = a.camera_rig;
      const Eigen::Vector3d g = cam + (v.tip_rig - cam) * (cam.z() / (cam.z() - v.tip_rig.z()));
      const Eigen::Vector2d far = a.centroid_m + a.far_m * a.axis;
      std::printf(" cam%d %.4f%s%s%s[far %.3f %.3f short_mm %.1f]", a.camera, l * z / (d + l), a.truncated ? "(cut)" : "", a.end_merged ? "(merged)" : "",
                  a.window ? "(window)" : "", far.x(), far.y(), (g.head<2>() - far).dot(a.axis) * 1e3);
    }
    std::printf("\n");
  }
  if (best > 0.002)
    std::printf("MISS frame %lld obj %d %s base (%.4f %.4f) h %.3f seen %d nearest %.1f mm%s\n", static_cast<long long>(fr.index), v.object->id,
                sim::Name(v.object->kind), v.base_rig.x(), v.base_rig.y(), v.object->height_m, v.cameras_seeing, best * 1e3,
                harness::Counted(run, v, harness::kCore) ? " core" : "");
  if (bh && best < 0.005 && verbose == 6 && harness::Counted(run, v, harness::kCore) &&
      v.object->kind == sim::ObjectKind::kUprightSpear) {
    std::printf("BASE %lld %d %.3f %.3f %.4f %.4f %.3f %zu %d\n", static_cast<long long>(fr.index), v.object->id,
                (bh->base_rig.x() - v.base_rig.x()) * 1e3, (bh->base_rig.y() - v.base_rig.y()) * 1e3, v.base_rig.x(),
                v.base_rig.y(), v.object->height_m, bh->arms.size(), v.cameras_seeing);
  }
  if (best > 0.002 && verbose == 5) {
    for (const Arm& a : fr.result.arms) {  // the arms whose line passes within 1 cm of the true base
      const Eigen::Vector2d d = v.base_rig.head<2>() - a.centroid_m;
      const double off = a.axis.x() * d.y() - a.axis.y() * d.x();
      if (std::abs(off) > 0.01) continue;
      char where[96];
      std::snprintf(where, sizeof where, " usable %d off_mm %.2f base_at %.3f", a.usable, off * 1e3, d.dot(a.axis));
      PrintArm(a, where);
    }
  }
}

// --verbose 7: a GAP line per hypothesis.
void PrintGaps(const harness::SimFrame& fr) {
  for (const fusion::Hypothesis& h : fr.result.hypotheses) {
    double nearest = 1e9;
    const harness::ObjectView* spear = nullptr;
    bool on_clutter = false;
    for (const harness::ObjectView& v : fr.objects) {
      const double d = (v.base_rig.head<2>() - h.base_rig).norm();
      if (harness::Standing(v.object->kind) && d < nearest) nearest = d, spear = &v;
      on_clutter = on_clutter || (!harness::Standing(v.object->kind) && harness::OnClutter(fr, v, h));
    }
    std::printf("GAP %lld %s %.1f clut %d n %zu h %.3f stem %.3f lb %d", static_cast<long long>(fr.index),
                spear ? sim::Name(spear->object->kind) : "none", nearest * 1e3, on_clutter, h.arms.size(), h.height_m,
                h.stem_length_m, h.stem_length_is_lower_bound);
    for (int ai : h.arms) {
      const Arm& a = fr.result.arms[ai];
      const double past = (h.base_rig - a.centroid_m).dot(a.axis) - a.near_m;
      std::printf(" | cam%d past %.1f d %.3f z %.3f cut %d sol %.2f", a.camera, past * 1e3,
                  (h.base_rig - a.camera_rig.head<2>()).norm(), a.camera_rig.z(), a.truncated, a.solidity);
    }
    std::printf("\n");
  }
}

// --verbose 1: every arm, hypothesis and object.
void PrintFrame(const harness::SimFrame& fr) {
  std::printf("frame %lld: %zu arms, %zu hypotheses\n", static_cast<long long>(fr.index), fr.result.arms.size(),
              fr.result.hypotheses.size());
  for (const Arm& a : fr.result.arms)
    std::printf("  arm cam%d c (%.4f %.4f) ax (%.4f %.4f) area %.2e len %.3f near %.3f w %.4f sol %.2f ray %.2f e %.2f S %.2f %s cut %d nadir (%.4f %.4f)\n",
                a.camera, a.centroid_m.x(), a.centroid_m.y(), a.axis.x(), a.axis.y(), a.area_m2, a.far_m - a.near_m, a.near_m, a.width_m,
                a.solidity, a.ray_angle_rad, a.eccentricity, a.score, a.usable ? "usable" : "", a.truncated,
                a.camera_rig.x(), a.camera_rig.y());
  for (const fusion::Hypothesis& h : fr.result.hypotheses)
    std::printf("  hyp (%.4f %.4f) h %.3f S %.2f t %.2f n %zu\n", h.base_rig.x(), h.base_rig.y(), h.height_m, h.score,
                h.length_t, h.camera_ids.size());
  for (const fusion::Hypothesis& h : fr.result.hypotheses)
    for (int ai : h.arms) {
      const Arm& a = fr.result.arms[ai];
      const double l = a.far_m - (h.base_rig - a.centroid_m).dot(a.axis);
      const double d = (h.base_rig - a.camera_rig.head<2>()).norm(), z = a.camera_rig.z();
      std::printf("    arm cam%d l %.4f d %.4f z %.3f h_i %.4f near_gap %.4f trunc %d\n", a.camera, l, d, z,
                  l * z / (d + l), (h.base_rig - a.centroid_m).dot(a.axis) - a.near_m, a.truncated);
    }
  for (const harness::ObjectView& v : fr.objects)
    std::printf("  obj %d %s base (%.4f %.4f) h %.3f seen %d inside %d\n", v.object->id, sim::Name(v.object->kind),
                v.base_rig.x(), v.base_rig.y(), v.object->height_m, v.cameras_seeing, v.arms_inside_region);
}

void PrintVerbose(const harness::SimRun& run, int verbose) {
  for (const harness::SimFrame& fr : run.frames) {
    if (verbose < 2) break;
    for (const harness::ObjectView& v : fr.objects) {
      if (!harness::Standing(v.object->kind)) PrintClutter(fr, v, verbose);
      if (v.cameras_seeing < 2 || !harness::Standing(v.object->kind)) continue;
      PrintStanding(run, fr, v, verbose);
    }
  }
  for (const harness::SimFrame& fr : run.frames) {
    if (verbose != 7) break;
    PrintGaps(fr);
  }
  for (const harness::SimFrame& fr : run.frames) {
    if (verbose != 1) break;
    PrintFrame(fr);
  }
}

void DumpTiles(const harness::SimRun& run, const std::string& dump_dir) {
  for (size_t k = 0; k < run.tiles.size(); ++k)
    for (const GroundTile& t : run.tiles[k]) {
      if (t.probability.empty()) continue;
      char name[256];
      std::snprintf(name, sizeof name, "%s/%06lld_%s_%.4f_%.4f.png", dump_dir.c_str(),
                    static_cast<long long>(run.rendered[k]->index), t.camera_id.c_str(), t.grid.origin_x_m, t.grid.origin_y_m);
      if (!cv::imwrite(name, t.probability)) throw std::runtime_error(std::string("--dump: cannot write ") + name);
    }
}

// Runs the sequence (or each seed of --seeds) and prints its figures.
int Run(EvalArgs a) {
  harness::SimRunOptions& o = a.o;
  if (!a.calibration_path.empty()) {
    const auto calibration = LoadConfig<calib::proto::Calibration>(a.calibration_path);
    for (const auto& c : calibration.camera()) o.warp_T_rig_cam[c.camera_id()] = ToPose(c.t_rig_cam());
  }
  const auto config = LoadConfig<config::FusionNodeConfig>(a.config_path);
  o.hypotheses = ToHypothesisOptions(config.hypotheses());
  const auto model = LoadConfig<config::LearnedModel>(a.model_path);
  o.model = &model;
  // Everything but the seed that the tiles depend on (the fusion config does not).
  std::ostringstream sim_key;
  sim_key << "preset " << o.preset << " cameras " << o.num_cameras << " " << o.width_px << "x" << o.height_px << " frames " << o.num_frames << " stride "
          << o.frame_stride << " speed " << o.speed_mps << " method " << static_cast<int>(o.method) << " labels "
          << o.label_maps << " model " << a.model_path << " calibration " << a.calibration_path;
  if (a.first_seed >= 0) {
    std::vector<harness::Figures> cores;
    for (int seed = a.first_seed; seed <= a.last_seed; ++seed) {
      o.seed = static_cast<uint64_t>(seed);
      cores.push_back(harness::Evaluate(RunWithTileCache(o, a.cache_dir, sim_key.str()), harness::kCore));
      std::printf("%s seed %d (core): %s\n", o.preset.c_str(), seed, cores.back().Summary().c_str());
    }
    std::printf("%s seeds %d-%d pooled (core): %s\n", o.preset.c_str(), a.first_seed, a.last_seed,
                harness::Pool(cores).Summary().c_str());
    return 0;
  }
  const harness::SimRun run = RunWithTileCache(o, a.cache_dir, sim_key.str());
  if (!a.dump_dir.empty()) DumpTiles(run, a.dump_dir);
  PrintVerbose(run, a.verbose);
  const harness::Figures f = harness::Evaluate(run);
  const harness::Figures core = harness::Evaluate(run, harness::kCore);
  std::printf("%s seed %llu, %d frames %dx%d, threshold %d, degraded instants %llu\n%s\n", o.preset.c_str(),
              static_cast<unsigned long long>(o.seed), o.num_frames, o.width_px, o.height_px, run.tile_threshold,
              static_cast<unsigned long long>(run.degraded_instants), f.Summary().c_str());
  std::printf("spears >= 8 cm tall, base >= 3 cm inside the region:\n%s\n", core.Summary().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return RunCommand("fusion_sim_eval", argc, argv, kSpec, kUsage, ParseArgs,
                    [](EvalArgs args) { return Run(std::move(args)); });
}
