// sim_render: renders a simulated sequence to a dataset folder (format: sim/README.md).
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "sim/dataset_writer.h"
#include "sim/sim_version.h"
#include "sim/sequence.h"
#include "sim/truth.h"

namespace {

using namespace asparagus;

constexpr const char* kUsage = R"(usage: sim_render --out=DIR [options]

Renders a simulated asparagus bed seen by the rig's cameras to a dataset (sim/README.md).
  --preset=P                scene, lighting and motion preset (default farm): lab, farm, calib,
                            or a colour stress preset (sim/README.md): field, field_warm,
                            field_cold, field_sun, field_wet, field_srgb, field_jpeg
  --seed=N                  scene, motion and noise seed (default 1)
  --cameras=N               number of cameras (default 3)
  --resolution=WxH          image size (default 2048x1536)
  --rate=HZ                 trigger rate (default 55)
  --pixel-format=F          bayer_rg8 (default), rgb8 or mono8
  --frames=N | --duration=S length of the sequence (default 110 frames; calib: 30)
  --speed=M_PER_S           rig speed, 0..2.5 (default 1.5; calib: 0)
  --speed-change=T:V        from T s ramp to V m/s over 0.5 s (repeatable)
  --bumps=0|1               rig height/pitch/roll bumps (farm: 1)
  --knock=C:T:RX:RY:RZ[:TX:TY:TZ]  camera C knocked at T s by rotations (deg, camera axes) and
                            translation (m, camera frame) (repeatable)
  --drop=C:F                camera C drops frame F (repeatable)
  --drop-probability=P      each camera drops each frame with probability P
  --spacing=M               mean distance between plants along the row
  --mix=U:L:C:Y             weights of upright, leaning, clump and lying placements
  --clutter=X               weeds, fern stalks, stones and straw (1 = farm, 0 = clean)
  --daylight=X              stray daylight strength (0 = off; farm 0.25)
  --shadows=0|1             soft lamp shadows (default 1)
  --colour-temperature=K    lamp colour temperature (default 5000)
  --sun=X                   sunlit bands across the bed, strength (0 = off; field_sun 2.5)
  --palette=classic|field   spear and weed colours (field* presets: field)
  --grass=X                 grass tufts per m^2 (field* presets: 3)
  --hose=Y                  a green drip hose along the bed at y = Y m (repeatable)
  --exposure=X              exposure scale (default 1)
  --encoding=linear|srgb    what the cameras deliver (default linear; field_srgb, field_jpeg: srgb)
  --jpeg-quality=Q          JPEG-compress each image at quality 1..100 (rgb8 only; 0 = off)
  --noise=0|1               sensor noise (default 1)
  --aa=N                    supersampling per axis near object edges (default 3)
  --labels                  also write 16-bit label images
  --threads=N               render threads (default: all cores; output does not depend on it)
  --version                 a hash of the simulator's sources: datasets cached under it are
                            rendered again when the simulator changes
)";

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string part;
  while (std::getline(in, part, sep)) out.push_back(part);
  return out;
}

double Number(const std::string& key, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0') throw std::invalid_argument("--" + key + ": '" + value + "' is not a number");
  return v;
}

int Run(int argc, char** argv) {
  std::vector<std::pair<std::string, std::string>> args;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--version") {
      std::printf("%s\n", ASPARAGUS_SIM_VERSION);
      return 0;
    }
    if (a.rfind("--", 0) != 0) throw std::invalid_argument("unexpected argument '" + a + "' (see --help)");
    const size_t eq = a.find('=');
    args.emplace_back(a.substr(2, eq == std::string::npos ? std::string::npos : eq - 2),
                      eq == std::string::npos ? "" : a.substr(eq + 1));
  }
  std::string preset = "farm";
  for (const auto& [k, v] : args) {
    if (k == "preset") preset = v;
  }
  sim::SimOptions o = sim::PresetOptions(preset);
  o.render.threads = 0;
  std::string out;
  bool frames_given = false;
  double duration_s = -1;
  for (const auto& [k, v] : args) {
    auto num = [&] { return Number(k, v); };
    auto parts = [&](size_t min, size_t max) {
      std::vector<std::string> p = Split(v, ':');
      if (p.size() < min || p.size() > max) throw std::invalid_argument("--" + k + "=" + v + ": wrong number of fields (see --help)");
      std::vector<double> n;
      for (const std::string& s : p) n.push_back(Number(k, s));
      return n;
    };
    if (k == "preset") {
    } else if (k == "out") {
      out = v;
    } else if (k == "seed") {
      o.seed = static_cast<uint64_t>(num());
    } else if (k == "cameras") {
      o.rig.num_cameras = static_cast<int>(num());
    } else if (k == "resolution") {
      const std::vector<std::string> wh = Split(v, 'x');
      if (wh.size() != 2) throw std::invalid_argument("--resolution: expected WxH, got '" + v + "'");
      o.rig.width_px = static_cast<int>(Number(k, wh[0]));
      o.rig.height_px = static_cast<int>(Number(k, wh[1]));
    } else if (k == "rate") {
      o.rig.frame_rate_hz = num();
    } else if (k == "pixel-format") {
      if (v == "bayer_rg8") o.rig.pixel_format = config::BAYER_RG8;
      else if (v == "rgb8") o.rig.pixel_format = config::RGB8;
      else if (v == "mono8") o.rig.pixel_format = config::MONO8;
      else throw std::invalid_argument("--pixel-format: '" + v + "' is not bayer_rg8, rgb8 or mono8");
    } else if (k == "frames") {
      o.num_frames = static_cast<int64_t>(num());
      frames_given = true;
    } else if (k == "duration") {
      duration_s = num();
    } else if (k == "speed") {
      o.motion.speed_mps = num();
    } else if (k == "speed-change") {
      const auto p = parts(2, 2);
      o.motion.speed_changes.push_back({p[0], p[1]});
    } else if (k == "bumps") {
      o.motion.bumps = num() != 0;
    } else if (k == "knock") {
      const auto p = parts(5, 8);
      sim::Knock knock;
      knock.camera = static_cast<int>(p[0]);
      knock.time_s = p[1];
      knock.rotation_deg = {p[2], p[3], p[4]};
      if (p.size() == 8) knock.translation_m = {p[5], p[6], p[7]};
      else if (p.size() != 5) throw std::invalid_argument("--knock: give 5 or 8 fields");
      o.motion.knocks.push_back(knock);
    } else if (k == "drop") {
      const auto p = parts(2, 2);
      o.motion.drops.push_back({static_cast<int>(p[0]), static_cast<int64_t>(p[1])});
    } else if (k == "drop-probability") {
      o.motion.drop_probability = num();
    } else if (k == "spacing") {
      o.scene.spacing_m = num();
    } else if (k == "mix") {
      const auto p = parts(4, 4);
      o.scene.mix_upright = p[0];
      o.scene.mix_leaning = p[1];
      o.scene.mix_clump = p[2];
      o.scene.mix_lying = p[3];
    } else if (k == "clutter") {
      o.scene.SetClutter(num());
    } else if (k == "daylight") {
      o.render.lighting.daylight_leak = num();
    } else if (k == "shadows") {
      o.render.lighting.shadows = num() != 0;
    } else if (k == "colour-temperature") {
      o.render.lighting.colour_temperature_k = num();
    } else if (k == "sun") {
      o.render.lighting.sun = num();
    } else if (k == "palette") {
      if (v == "classic") o.scene.palette = sim::Palette::kClassic;
      else if (v == "field") o.scene.palette = sim::Palette::kField;
      else throw std::invalid_argument("--palette: '" + v + "' is not classic or field");
    } else if (k == "grass") {
      o.scene.grass_per_m2 = num();
    } else if (k == "hose") {
      o.scene.hose_y_m.push_back(num());
    } else if (k == "encoding") {
      if (v == "linear") o.render.sensor.encoding = sim::SensorOptions::Encoding::kLinear;
      else if (v == "srgb") o.render.sensor.encoding = sim::SensorOptions::Encoding::kSrgb;
      else throw std::invalid_argument("--encoding: '" + v + "' is not linear or srgb");
    } else if (k == "jpeg-quality") {
      o.render.sensor.jpeg_quality = static_cast<int>(num());
    } else if (k == "exposure") {
      o.render.sensor.exposure = num();
    } else if (k == "noise") {
      o.render.sensor.noise = num() != 0;
    } else if (k == "aa") {
      o.render.aa_per_axis = static_cast<int>(num());
    } else if (k == "labels") {
      o.render.labels = true;
    } else if (k == "threads") {
      o.render.threads = static_cast<int>(num());
    } else {
      throw std::invalid_argument("unknown option --" + k + " (see --help)");
    }
  }
  if (out.empty()) throw std::invalid_argument("give the dataset folder: --out=DIR (see --help)");
  if (duration_s >= 0) {
    if (frames_given) throw std::invalid_argument("give --frames or --duration, not both");
    o.num_frames = static_cast<int64_t>(duration_s * o.rig.frame_rate_hz + 0.5);
  }
  o.render.noise_seed = o.seed;

  const sim::Simulation simulation = sim::MakeSimulation(o);
  const sim::Renderer renderer(simulation.scene, simulation.rig, o.render);
  sim::DatasetWriter writer(out, simulation.rig, o.render.labels);
  std::fprintf(stderr, "sim_render: preset %s seed %llu, %d cameras %dx%d, %lld frames, %zu objects -> %s\n",
               preset.c_str(), static_cast<unsigned long long>(o.seed), o.rig.num_cameras, o.rig.width_px,
               o.rig.height_px, static_cast<long long>(o.num_frames), simulation.scene.objects.size(), out.c_str());
  for (const sim::FrameState& f : simulation.frames) {
    writer.WriteFrame(f, renderer.RenderAll(f));
    if (f.index % 10 == 0 || f.index + 1 == o.num_frames) {
      std::fprintf(stderr, "\rframe %lld/%lld", static_cast<long long>(f.index + 1), static_cast<long long>(o.num_frames));
    }
  }
  writer.Finish(sim::MakeTruth(simulation));
  std::fprintf(stderr, "\ndone\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_render: %s\n", e.what());
    return 2;
  }
}
