// sim_render: renders a simulated sequence to a dataset folder (format: sim/README.md).
#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/command_line.h"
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

const CommandSpec kSpec{{"--out", "--preset", "--seed", "--cameras", "--resolution", "--rate", "--pixel-format",
                         "--frames", "--duration", "--speed", "--speed-change", "--bumps", "--knock", "--drop",
                         "--drop-probability", "--spacing", "--mix", "--clutter", "--daylight", "--shadows",
                         "--colour-temperature", "--sun", "--palette", "--grass", "--hose", "--exposure",
                         "--encoding", "--jpeg-quality", "--noise", "--aa", "--threads"},
                        {"--labels", "--version"}};

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string part;
  while (std::getline(in, part, sep)) out.push_back(part);
  return out;
}

// "A:B:C" of option `name`: as many numbers as one of `counts`.
std::vector<double> Fields(const std::string& name, const std::string& value, const std::vector<size_t>& counts) {
  const std::vector<std::string> parts = Split(value, ':');
  if (std::find(counts.begin(), counts.end(), parts.size()) == counts.end()) {
    std::string allowed;
    for (size_t n : counts) allowed += (allowed.empty() ? "" : " or ") + std::to_string(n);
    throw UsageError(name + "=" + value + ": give " + allowed + " fields separated by ':'");
  }
  std::vector<double> n;
  for (const std::string& p : parts) n.push_back(CommandLine::ParseNumber(name, p));
  return n;
}

// The value of option `name` among `choices` (the text a user gives -> its value).
template <class T>
T Choice(const CommandLine& c, const std::string& name, const std::vector<std::pair<std::string, T>>& choices, T fallback) {
  if (!c.Has(name)) return fallback;
  const std::string v = c.Text(name);
  std::string known;
  for (const auto& [text, value] : choices) {
    if (v == text) return value;
    known += (known.empty() ? "" : ", ") + text;
  }
  throw UsageError(name + ": '" + v + "' is not one of " + known);
}

struct Args {
  bool version = false;
  std::string out, preset;
  sim::SimOptions options;
};

void ParseRig(const CommandLine& c, sim::SimOptions* o) {
  o->rig.num_cameras = static_cast<int>(c.Integer("--cameras", o->rig.num_cameras, 1));
  if (c.Has("--resolution")) {
    const std::vector<std::string> wh = Split(c.Text("--resolution"), 'x');
    if (wh.size() != 2) throw UsageError("--resolution: expected WxH, got '" + c.Text("--resolution") + "'");
    o->rig.width_px = static_cast<int>(CommandLine::ParseInteger("--resolution", wh[0], 1));
    o->rig.height_px = static_cast<int>(CommandLine::ParseInteger("--resolution", wh[1], 1));
  }
  o->rig.frame_rate_hz = c.Number("--rate", o->rig.frame_rate_hz);
  o->rig.pixel_format = Choice<config::PixelFormat>(
      c, "--pixel-format", {{"bayer_rg8", config::BAYER_RG8}, {"rgb8", config::RGB8}, {"mono8", config::MONO8}},
      o->rig.pixel_format);
}

void ParseMotion(const CommandLine& c, sim::SimOptions* o) {
  if (c.Has("--frames") && c.Has("--duration")) throw UsageError("give --frames or --duration, not both");
  o->num_frames = c.Integer("--frames", o->num_frames);
  if (c.Has("--duration")) o->num_frames = static_cast<int64_t>(c.Number("--duration", 0) * o->rig.frame_rate_hz + 0.5);
  o->motion.speed_mps = c.Number("--speed", o->motion.speed_mps);
  for (const std::string& v : c.All("--speed-change")) {
    const auto p = Fields("--speed-change", v, {2});
    o->motion.speed_changes.push_back({p[0], p[1]});
  }
  if (c.Has("--bumps")) o->motion.bumps = c.Number("--bumps", 0) != 0;
  for (const std::string& v : c.All("--knock")) {
    const auto p = Fields("--knock", v, {5, 8});
    sim::Knock knock;
    knock.camera = static_cast<int>(p[0]);
    knock.time_s = p[1];
    knock.rotation_deg = {p[2], p[3], p[4]};
    if (p.size() == 8) knock.translation_m = {p[5], p[6], p[7]};
    o->motion.knocks.push_back(knock);
  }
  for (const std::string& v : c.All("--drop")) {
    const auto p = Fields("--drop", v, {2});
    o->motion.drops.push_back({static_cast<int>(p[0]), static_cast<int64_t>(p[1])});
  }
  o->motion.drop_probability = c.Number("--drop-probability", o->motion.drop_probability);
}

void ParseScene(const CommandLine& c, sim::SimOptions* o) {
  o->scene.spacing_m = c.Number("--spacing", o->scene.spacing_m);
  if (c.Has("--mix")) {
    const auto p = Fields("--mix", c.Text("--mix"), {4});
    o->scene.mix_upright = p[0];
    o->scene.mix_leaning = p[1];
    o->scene.mix_clump = p[2];
    o->scene.mix_lying = p[3];
  }
  if (c.Has("--clutter")) o->scene.SetClutter(c.Number("--clutter", 0));
  o->scene.palette = Choice<sim::Palette>(c, "--palette", {{"classic", sim::Palette::kClassic}, {"field", sim::Palette::kField}},
                                          o->scene.palette);
  o->scene.grass_per_m2 = c.Number("--grass", o->scene.grass_per_m2);
  for (const std::string& v : c.All("--hose")) o->scene.hose_y_m.push_back(CommandLine::ParseNumber("--hose", v));
}

void ParseRender(const CommandLine& c, sim::SimOptions* o) {
  sim::RenderOptions& r = o->render;
  r.lighting.daylight_leak = c.Number("--daylight", r.lighting.daylight_leak);
  if (c.Has("--shadows")) r.lighting.shadows = c.Number("--shadows", 0) != 0;
  r.lighting.colour_temperature_k = c.Number("--colour-temperature", r.lighting.colour_temperature_k);
  r.lighting.sun = c.Number("--sun", r.lighting.sun);
  using Encoding = sim::SensorOptions::Encoding;
  r.sensor.encoding = Choice<Encoding>(c, "--encoding", {{"linear", Encoding::kLinear}, {"srgb", Encoding::kSrgb}},
                                       r.sensor.encoding);
  r.sensor.jpeg_quality = static_cast<int>(c.Integer("--jpeg-quality", r.sensor.jpeg_quality, 0));
  r.sensor.exposure = c.Number("--exposure", r.sensor.exposure);
  if (c.Has("--noise")) r.sensor.noise = c.Number("--noise", 0) != 0;
  r.aa_per_axis = static_cast<int>(c.Integer("--aa", r.aa_per_axis));
  r.labels = c.Has("--labels");
  r.threads = static_cast<int>(c.Integer("--threads", 0, 0));
}

Args Parse(const CommandLine& c) {
  Args a;
  a.version = c.Has("--version");
  if (a.version) return a;
  a.out = c.Required("--out");
  a.preset = c.Text("--preset", "farm");
  try {
    a.options = sim::PresetOptions(a.preset);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--preset: ") + e.what());
  }
  a.options.seed = static_cast<uint64_t>(c.Integer("--seed", static_cast<long>(a.options.seed), 0));
  ParseRig(c, &a.options);
  ParseMotion(c, &a.options);
  ParseScene(c, &a.options);
  ParseRender(c, &a.options);
  a.options.render.noise_seed = a.options.seed;
  if (std::string problems = a.options.Problems(); !problems.empty()) {
    problems.pop_back();  // each problem ends its line
    throw UsageError(problems);
  }
  return a;
}

int Render(const Args& a) {
  if (a.version) {
    std::printf("%s\n", ASPARAGUS_SIM_VERSION);
    return 0;
  }
  const sim::SimOptions& o = a.options;
  const sim::Simulation simulation = sim::MakeSimulation(o);
  const sim::Renderer renderer(simulation.scene, simulation.rig, o.render);
  sim::DatasetWriter writer(a.out, simulation.rig, o.render.labels);
  std::fprintf(stderr, "sim_render: preset %s seed %llu, %d cameras %dx%d, %lld frames, %zu objects -> %s\n",
               a.preset.c_str(), static_cast<unsigned long long>(o.seed), o.rig.num_cameras, o.rig.width_px,
               o.rig.height_px, static_cast<long long>(o.num_frames), simulation.scene.objects.size(), a.out.c_str());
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
  return asparagus::RunCommand("sim_render", argc, argv, kSpec, kUsage, Parse, Render);
}
