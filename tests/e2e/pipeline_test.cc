// The main job end to end (issue 9): deploy/run_system.sh renders a short stretch of the lab bed,
// runs every process over DDS and the monitor compares the harvest targets with the truth. Asserts
// the figures the pipeline reaches today (docs/EVALUATION.md), so that no change makes them worse
// quietly, and that the run ends cleanly: no restarts, no shared memory left behind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common/rig.h"
#include "common/time.h"
#include "deploy/eval/evaluation.h"
#include "sim/dataset.h"
#include "tests/support/test_support.h"

namespace {

// The CI gate's figures with their margins. Measured (farm seed 1, 3 m, 640x480, lockstep, at
// 78ba01f): 10 standing spears and 8 lying spears / weeds crossing, 6 of 7 right away from the
// boundaries, base RMSE 2.29 mm, stem length RMSE 29.4 mm, no duplicate, 1 target off any object.
constexpr int kFarmGateStanding = 8;
constexpr double kFarmGateRight = 0.6;
constexpr double kFarmGateBaseRmseMm = 3.5;
constexpr double kFarmGateStemRmseMm = 45;
constexpr int kFarmGateDuplicates = 3;
constexpr int kFarmGateUnmatched = 2;

using asparagus::testing::FileText;

// The number after "key": in a flat JSON text; NaN when absent.
double JsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch m;
  return std::regex_search(json, m, re) ? std::stod(m[1]) : std::nan("");
}

// Shared-memory files of the run's DDS domain (42: ports 17900..18149).
int DomainSegments() {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    if (std::regex_search(name, std::regex("fastrtps_port(179[0-9][0-9]|18[01][0-9][0-9])"))) ++n;
  }
  return n;
}

// One run of the main job into `out` with `options`: its exit status and output.
std::pair<int, std::string> RunMainJob(const std::string& options, const std::string& out) {
  const std::string command = std::string("bash ") + ASPARAGUS_SOURCE_DIR "/deploy/run_system.sh --build " +
                              ASPARAGUS_BINARY_DIR " " + options + " --out " + out + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return {-1, "popen failed: " + command};
  std::string output;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) output.append(buffer.data(), n);
  return {pclose(pipe), output};
}

// One realtime run of the main job on 3 m of the lab bed into `out`: its exit status and output.
std::pair<int, std::string> RunShortLab(const std::string& out) {
  // At half the rig's trigger rate: at 55 Hz the whole system needs about both cores of a 2-core
  // machine, so that cameras' tiles arrive late and instants go degraded at random (run to run,
  // 20-60 of ~110 instants), and so do the figures. At 27.5 Hz 4 of ~120 are.
  return RunMainJob("--resolution 640x480 --length-m 3 --rate-hz 27.5", out);
}

// The CI gate's clutter guard: no harvest target on a lying spear, weed or fern. It means
// something only on a bed where they cross the view.
::testing::AssertionResult NoTargetOnClutter(const asparagus::eval::Evaluation& e) {
  if (e.expected_never() < 3) {
    return ::testing::AssertionFailure() << "only " << e.expected_never() << " lying spears / weeds crossed the view";
  }
  if (e.targets_on_never() != 0) {
    return ::testing::AssertionFailure() << e.targets_on_never() << " target(s) on lying spears / weeds";
  }
  return ::testing::AssertionSuccess();
}

TEST(PipelineTest, ShortLabRunReachesTodaysFigures) {
  asparagus::testing::TempDir dir;
  const int segments_before = DomainSegments();
  // The cameras run in real time, so a machine that stops every process for seconds (seen once in
  // CI: all three cameras skipped the same ~72 triggers, and 65 of 110 instants were fused) cuts
  // the run short of the bed and of its spears. Such a run says nothing of the figures: it is run
  // again, once, and a second one fails the test.
  std::string out, output, json, context;
  for (int attempt = 1; attempt <= 2; ++attempt) {
    out = dir.path() + "/run" + std::to_string(attempt);
    int status = 0;
    std::tie(status, output) = RunShortLab(out);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output;
    json = FileText(out + "/evaluation.json");
    ASSERT_FALSE(json.empty()) << output;
    // What a failure prints: the figures and every node's summary (the run's folder is removed).
    context = json + "\n" + FileText(out + "/summary.txt");
    const double instants = JsonNumber(json, "instants"), triggers = JsonNumber(json, "triggers");
    ASSERT_GT(triggers, 0) << context;
    if (instants >= 0.8 * triggers) break;
    std::printf("Run %d fused %.0f of %.0f instants: the machine did not keep up.%s\n", attempt, instants, triggers,
                attempt < 2 ? " Running again." : "");
    ASSERT_LT(attempt, 2) << "two runs in a row fused fewer than 80% of the instants\n" << context;
  }
  EXPECT_NE(output.find("run summary"), std::string::npos) << output;
  EXPECT_NE(output.find("every process ran without a restart"), std::string::npos) << output;
  EXPECT_TRUE(std::filesystem::exists(out + "/bed.png"));
  // The live view is one of the job's processes, on the port the summary names.
  EXPECT_TRUE(std::regex_search(output, std::regex(R"(\n  asparagus_bridge \[[^\n]* port=8765\b)"))) << output;
  EXPECT_NE(output.find("Live view: http://127.0.0.1:8765/"), std::string::npos) << output;
  // Issue 36's budget: every stage reported by its node, with a p50 and a p99.
  for (const char* stage : {"capture and queue (trigger to frame in hand)", "map and warp", "tile conversion and write",
                            "tile transfer (DDS)", "fusion's wait for an instant's tiles", "fusion",
                            "hypotheses transfer (DDS)", "tracker step"}) {
    EXPECT_TRUE(std::regex_search(output, std::regex("\n  " + std::regex_replace(stage, std::regex(R"([()])"), R"(\$&)") +
                                                     R"( +[0-9]+\.[0-9]+ / +[0-9]+\.[0-9]+\n)")))
        << stage << "\n" << output;
  }

  // The simulated odometry follows the served rate: the tracker's gate, which refuses odometry that
  // disagrees with the flow, takes nearly all of it (served at half the rendered rate, it had said
  // twice the speed: 50-64 of 66-117 steps refused).
  std::smatch steps, odometry;
  ASSERT_TRUE(std::regex_search(output, steps, std::regex(R"(tracker_node \[[^\]]*\]: steps ([0-9]+))"))) << output;
  ASSERT_TRUE(std::regex_search(output, odometry, std::regex(R"(odometry [0-9]+ \(rejected ([0-9]+)\))"))) << output;
  EXPECT_LE(std::stoi(odometry[1]), std::stoi(steps[1]) / 10) << context;

  // Today, at 27.5 Hz: 6 spears cross the view; 5 of 5 decisions right away from the
  // boundaries; base RMSE 0.9-1.0 mm; height RMSE 2.2 mm (3 runs). Before 5d2a51b (a leaning
  // spear's one-ray stems outweighed its triangulated ones), over 21 idle runs: base RMSE
  // 1.2-1.9 mm, height RMSE 12.3-12.4 mm; beside two busy loops (10 runs): 9.0-12.8 mm.
  EXPECT_GE(JsonNumber(json, "expected_standing"), 3) << context;
  EXPECT_GE(JsonNumber(json, "far_from_boundary_right"), 0.6 * JsonNumber(json, "far_from_boundary")) << context;
  EXPECT_LE(JsonNumber(json, "unmatched_targets"), 1) << context;
  EXPECT_EQ(JsonNumber(json, "targets_on_never"), 0) << context;
  EXPECT_LE(JsonNumber(json, "base_rmse_mm"), 2.5) << context;
  EXPECT_LE(JsonNumber(json, "stem_length_rmse_mm"), 25.0) << context;
  EXPECT_LE(JsonNumber(json, "duplicate_targets"), 4) << context;
  EXPECT_EQ(DomainSegments(), segments_before) << "the run left shared-memory segments behind";
}

// Lockstep pacing (deploy/README.md): every trigger fires once every process has finished the one
// before, so two runs of one bed give the same outputs, byte for byte, whatever the machine does.
TEST(PipelineTest, LockstepRunsOfOneBedGiveTheSameEvaluation) {
  asparagus::testing::TempDir dir;
  const std::string options = "--pace lockstep --resolution 640x480 --length-m 3";
  std::string json[2], targets[2];
  for (int run = 0; run < 2; ++run) {
    const std::string out = dir.path() + "/run" + std::to_string(run);
    const auto [status, output] = RunMainJob(options, out);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output;
    json[run] = FileText(out + "/evaluation.json");
    targets[run] = FileText(out + "/targets.csv");
    ASSERT_FALSE(json[run].empty()) << output;
    EXPECT_NE(output.find("Pacing: lockstep"), std::string::npos) << output;
    EXPECT_NE(json[run].find("\"pacing\": \"lockstep\""), std::string::npos) << json[run];
    EXPECT_EQ(JsonNumber(json[run], "lockstep_stalls"), 0) << output;
    EXPECT_GE(JsonNumber(json[run], "targets"), 3) << json[run];
  }
  // A lost frame would hold a lockstep run for good: the simulated cameras, which cannot resend a
  // packet, give a frame a minute to arrive whole.
  const asparagus::config::Rig rig = asparagus::LoadRig(dir.path() + "/run0/config/rig.pbtxt");
  ASSERT_EQ(rig.camera_size(), 3);
  for (const auto& camera : rig.camera()) EXPECT_EQ(camera.aravis().frame_retention_s(), 60) << camera.id();
  EXPECT_EQ(json[0], json[1]);
  EXPECT_EQ(targets[0], targets[1]);
}

// The CI gate on a cluttered farm bed, in lockstep: today's figures with a margin, and no target on
// a lying spear or weed, on a bed where at least 3 of them cross the view. The guard is then shown
// to fail: the run's own targets plus one on a lying spear, scored again, break it.
TEST(PipelineTest, ClutteredFarmBedInLockstepReachesTodaysFiguresWithNoTargetOnClutter) {
  asparagus::testing::TempDir dir;
  const std::string out = dir.path() + "/farm";
  const auto [status, output] = RunMainJob("--pace lockstep --preset farm --resolution 640x480 --length-m 3", out);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output;
  const asparagus::eval::Evaluation e = asparagus::eval::ReadEvaluation(out + "/evaluation.json");
  const std::string context = FileText(out + "/summary.txt");
  EXPECT_EQ(e.lockstep_stalls(), 0) << context;
  EXPECT_TRUE(NoTargetOnClutter(e)) << context;
  // Today (farm seed 1, 3 m, 640x480, lockstep): see kFarmGate* below for the figures and margins.
  EXPECT_GE(e.expected_standing(), kFarmGateStanding) << context;
  EXPECT_GE(e.far_from_boundary_right(), kFarmGateRight * e.far_from_boundary()) << context;
  EXPECT_LE(e.base_rmse_mm(), kFarmGateBaseRmseMm) << context;
  EXPECT_LE(e.stem_length_rmse_mm(), kFarmGateStemRmseMm) << context;
  EXPECT_LE(e.duplicate_targets(), kFarmGateDuplicates) << context;
  EXPECT_LE(e.unmatched_targets(), kFarmGateUnmatched) << context;

  // The guard fails on a target put on a lying spear: at a crossed one's base, halfway through.
  const asparagus::sim::Dataset dataset = asparagus::sim::ReadDataset(e.dataset());
  std::vector<asparagus::eval::Target> targets = asparagus::eval::ReadTargets(out + "/targets.csv");
  const int64_t frame = (e.first_frame() + e.last_frame()) / 2;
  asparagus::Pose3 T_field_rig = asparagus::Pose3::Identity();
  for (const auto& f : dataset.truth.frame()) {
    if (f.frame_index() == frame) T_field_rig = asparagus::ToPose(f.t_field_rig());
  }
  for (const auto& x : e.crossed()) {
    if (x.truth() != "never") continue;
    for (const auto& o : dataset.truth.object()) {
      if (o.id() != x.object()) continue;
      asparagus::eval::Target fake;
      fake.decision = 1;
      fake.frame_index = frame;
      fake.cut_point_rig = T_field_rig.inverse() * Eigen::Vector3d(o.base_field_m().x(), o.base_field_m().y(), 0.02);
      targets.push_back(fake);
    }
    break;
  }
  asparagus::eval::Options options;
  options.region = asparagus::ToGroundGrid(dataset.rig.ground_region());
  const asparagus::eval::Evaluation tampered =
      asparagus::eval::Evaluate(dataset.truth, targets, options, e.first_frame(), e.last_frame());
  EXPECT_EQ(tampered.targets_on_never(), e.targets_on_never() + 1);
  EXPECT_FALSE(NoTargetOnClutter(tampered)) << "the clutter guard cannot fail";
}

// argv run inside the network and mount namespaces of process `pid` (the main job's supervisor).
std::vector<std::string> InNamespaceOf(pid_t pid, std::vector<std::string> argv) {
  argv.insert(argv.begin(), {"/usr/bin/nsenter", "--target", std::to_string(pid), "--net", "--mount"});
  return argv;
}

// What a ROS 2 tool (ros2_listen: Cyclone DDS readers as rmw_cyclonedds makes them) receives from
// the running job: the ground image of the rig's region, mono8, wall-clock stamps of this run, and
// the diagnostics of every node on reliable and best-effort readers.
void ExpectRos2ToolsReadTheJob(pid_t job, const std::string& out, asparagus::TimeNs started) {
  const asparagus::GroundGrid grid = asparagus::ToGroundGrid(asparagus::LoadRig(out + "/config/rig.pbtxt").ground_region());
  std::string nodes = "fusion_node,tracker_node,calib_node,asparagus_bridge";
  for (const char* cam : {"cam0", "cam1", "cam2"}) nodes += std::string(",camera_node/") + cam;
  const std::string log = out + "/ros2_listen.log";
  asparagus::testing::ChildProcess listen(
      InNamespaceOf(job, {ASPARAGUS_BINARY_DIR "/bin/ros2_listen", "42", "3", nodes, "60"}), log);
  int status = 0;
  ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return !listen.Running(&status); }, std::chrono::seconds(90)));
  const std::string text = FileText(log);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << text;
  EXPECT_NE(text.find("type rt/asparagus/ground_image sensor_msgs::msg::dds_::Image_"), std::string::npos) << text;
  EXPECT_NE(text.find("type rt/diagnostics diagnostic_msgs::msg::dds_::DiagnosticArray_"), std::string::npos) << text;
  const std::regex image(R"(image width=(\d+) height=(\d+) encoding=(\S+) is_bigendian=0 step=(\d+) bytes=(\d+) )"
                         R"(frame_id=rig stamp_ns=(\d+))");
  int images = 0;
  for (std::sregex_iterator m(text.begin(), text.end(), image), end; m != end; ++m, ++images) {
    EXPECT_EQ(std::stoi((*m)[1]), grid.width_px) << m->str();
    EXPECT_EQ(std::stoi((*m)[2]), grid.height_px) << m->str();
    EXPECT_EQ((*m)[3], "mono8");
    EXPECT_EQ(std::stoi((*m)[4]), grid.width_px);
    EXPECT_EQ(std::stoll((*m)[5]), int64_t{grid.width_px} * grid.height_px);
    EXPECT_GT(std::stoll((*m)[6]), started) << "not a stamp of this run: " << m->str();
    EXPECT_LT(std::stoll((*m)[6]), asparagus::WallClockNow()) << m->str();
  }
  EXPECT_GE(images, 3) << text;
  const std::regex status_line(R"(status reader=\S+ name=\S+ level=(\d+) values=(\d+))");
  for (std::sregex_iterator m(text.begin(), text.end(), status_line), end; m != end; ++m) {
    EXPECT_LE(std::stoi((*m)[1]), 3) << m->str();
    EXPECT_GT(std::stoi((*m)[2]), 0) << m->str();
  }
}

// Ctrl-C in the middle of a run stops every process cleanly and leaves no shared memory behind.
// Before that, a ROS 2 tool reads the running job's image and diagnostics.
TEST(PipelineTest, InterruptStopsEveryProcessCleanly) {
  asparagus::testing::TempDir dir;
  const int segments_before = DomainSegments();
  const asparagus::TimeNs started = asparagus::WallClockNow();
  const std::string log = dir.path() + "/run.log";
  asparagus::testing::ChildProcess run({"/bin/bash", ASPARAGUS_SOURCE_DIR "/deploy/run_system.sh", "--build",
                                        ASPARAGUS_BINARY_DIR, "--resolution", "640x480", "--length-m", "3", "--out",
                                        dir.path() + "/out"},
                                       log);
  // Interrupt once the pipeline is producing hypotheses.
  ASSERT_TRUE(asparagus::testing::WaitUntil([&] { return FileText(log).find("  t = ") != std::string::npos; },
                                            std::chrono::seconds(300), std::chrono::milliseconds(50)))
      << FileText(log);
  ExpectRos2ToolsReadTheJob(run.pid(), dir.path() + "/out", started);
  const int status = run.Stop(std::chrono::seconds(60));
  const std::string output = FileText(log);
  ASSERT_NE(status, -1) << "the system did not stop within 60 s\n" << output;
  EXPECT_EQ(output.find("did not stop in time"), std::string::npos) << output;
  for (const char* node :
       {"camera_node/cam0", "camera_node/cam1", "camera_node/cam2", "fusion_node", "tracker_node", "asparagus_bridge"}) {
    EXPECT_NE(output.find(std::string(node) + ": stopped (exit code 0)"), std::string::npos) << node << "\n" << output;
  }
  EXPECT_EQ(DomainSegments(), segments_before) << "the run left shared-memory segments behind";
}

}  // namespace
