// The layering of the source tree, checked on every #include "..." of every source file (issue 30):
// common/ is below everything; a node's library (its folder, and internal/) sees only common/'s
// non-DDS part and itself; its executable (node/) adds common/'s DDS part and the messages; its
// tools and tests add the simulator, the shared harness and the other nodes' configuration
// schemas, never another node's code; nothing includes an executable's, a tool's or a test's folder
// but those folders themselves (and the test support). A violation names the file, the line, the
// include and the rule.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kNodes = {"camera_node", "fusion_node", "tracker_node", "calib_node"};
// Generated message headers (idl/), and common/'s DDS part: for executables, tools and tests only.
const std::vector<std::string> kMessages = {"asparagus_msgs/", "builtin_interfaces/", "diagnostic_msgs/",
                                            "geometry_msgs/", "sensor_msgs/", "std_msgs/", "idl/"};
const std::vector<std::string> kCommonDds = {"common/dds.h", "common/diagnostics.h", "common/progress.h",
                                             "common/contract_msgs.h", "common/msg_conversions.h",
                                             "common/topics.h", "common/raw_dds.h", "common/topic_catalogue.h",
                                             "common/feature_msgs.h", "common/frame_msgs.h"};

bool StartsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
bool AnyPrefix(const std::string& s, const std::vector<std::string>& prefixes) {
  for (const std::string& p : prefixes) {
    if (StartsWith(s, p)) return true;
  }
  return false;
}
bool IsProtoHeader(const std::string& include) {
  return include.size() > 5 && include.compare(include.size() - 5, 5, ".pb.h") == 0;
}

// What a file of the tree is, for the rules.
struct Unit {
  enum Kind { kCommon, kLibrary, kExecutable, kToolOrTest, kSim, kSimTool, kHarness, kOther } kind = kOther;
  std::string node;  // for kLibrary, kExecutable, kToolOrTest of a node folder
};

Unit Classify(const std::string& path) {
  Unit u;
  if (StartsWith(path, "common/")) return {Unit::kCommon, ""};
  if (StartsWith(path, "harness/")) return {Unit::kHarness, ""};
  if (StartsWith(path, "sim/")) {
    const bool tool = StartsWith(path, "sim/tools/") || StartsWith(path, "sim/test/") || StartsWith(path, "sim/bench/") ||
                      StartsWith(path, "sim/gige/test/") || path.find("_main.cc") != std::string::npos ||
                      path == "sim/gige/sim_serve.cc" || path == "sim/gige/sim_gige_rate.cc" ||
                      StartsWith(path, "sim/gige/lockstep_trigger");
    return {tool ? Unit::kSimTool : Unit::kSim, ""};
  }
  const bool test = path.size() > 8 && path.compare(path.size() - 8, 8, "_test.cc") == 0;
  for (const std::string& n : kNodes) {
    if (!StartsWith(path, n + "/")) continue;
    if (test) return {Unit::kToolOrTest, n};
    const std::string rest = path.substr(n.size() + 1);
    if (StartsWith(rest, "node/")) return {Unit::kExecutable, n};
    if (StartsWith(rest, "tools/") || rest.find("test/") != std::string::npos) return {Unit::kToolOrTest, n};
    return {Unit::kLibrary, n};
  }
  return u;
}

// Empty when `include` is allowed in `path`, otherwise the rule it breaks.
std::string Violation(const std::string& path, const std::string& include) {
  const Unit u = Classify(path);
  const bool message = AnyPrefix(include, kMessages);
  const bool common_dds = AnyPrefix(include, kCommonDds);
  auto own_node = [&](const std::string& n) { return StartsWith(include, n + "/"); };
  auto into_executable_folders = [&] {
    for (const std::string& n : kNodes) {
      if (StartsWith(include, n + "/node/") || StartsWith(include, n + "/tools/") ||
          include.find(n + "/test/") != std::string::npos)
        return true;
    }
    return false;
  };
  switch (u.kind) {
    case Unit::kCommon:
      if (StartsWith(include, "common/") || message) return "";
      return "common/ includes only common/ and the messages";
    case Unit::kLibrary:
      // It records frames to MCAP and reads them back: recording/'s MCAP libraries, the frame's
      // message (common/frame_msgs.h) and its schema text, nothing else of DDS.
      if (u.node == "camera_node" && StartsWith(path, "camera_node/capture/") &&
          (include == "recording/mcap.h" || include == "recording/recorder.h" || include == "recording/file_io.h" ||
           include == "common/frame_msgs.h" || include == "idl/idl_schemas.h"))
        return "";
      if (message || common_dds) return "a node's library has no DDS: it cannot include " + include;
      if (StartsWith(include, u.node + "/node/") || StartsWith(include, u.node + "/tools/") ||
          include.find("/test/") != std::string::npos)
        return "a library includes no executable, tool or test folder";
      if (StartsWith(include, "common/") || own_node(u.node)) return "";
      // The capture adaptor reads datasets in their one format.
      if (u.node == "camera_node" && StartsWith(path, "camera_node/capture/") && include == "sim/dataset.h") return "";
      return "a node's library includes only common/ and its own folder";
    case Unit::kExecutable:
      if (StartsWith(include, u.node + "/tools/") || include.find("/test/") != std::string::npos)
        return "an executable includes no tool or test folder";
      if (StartsWith(include, "common/") || message || own_node(u.node)) return "";
      return "a node's executable includes only common/, the messages and its own node";
    case Unit::kToolOrTest:
      // The capture adaptor's tests write and read frame recordings in memory.
      if (u.node == "camera_node" && StartsWith(path, "camera_node/capture/test/") &&
          (include == "recording/mcap.h" || include == "recording/test/memory_sink.h"))
        return "";
      if (StartsWith(include, "common/") || message || own_node(u.node) || StartsWith(include, "sim/") ||
          StartsWith(include, "harness/") || StartsWith(include, "tests/support/") || IsProtoHeader(include))
        return "";
      return "a node's tools and tests include no other node's code (the shared harness is harness/)";
    case Unit::kSim:
      if (message || common_dds) return "the simulator's library has no DDS: it cannot include " + include;
      if (StartsWith(include, "common/") || StartsWith(include, "sim/")) return "";
      return "the simulator's library includes only common/ and sim/";
    case Unit::kSimTool:
      if (into_executable_folders()) return "the simulator's tools include no node's executable, tool or test";
      if (StartsWith(include, "common/") || message || StartsWith(include, "sim/") ||
          StartsWith(include, "tests/support/") || IsProtoHeader(include))
        return "";
      return "the simulator's tools include only common/, the messages and sim/";
    case Unit::kHarness:
      if (message || common_dds) return "the harness has no DDS";
      if (into_executable_folders()) return "the harness includes no node's executable, tool or test";
      return "";
    case Unit::kOther:
      if (into_executable_folders() && !StartsWith(path, "tests/")) {
        return "only a node's own tools and tests (and tests/) include its executable, tool or test folders";
      }
      return "";
  }
  return "";
}

TEST(LayeringTest, EveryIncludeKeepsToItsLayer) {
  const fs::path root = ASPARAGUS_SOURCE_DIR;
  const std::regex include_line(R"re(^\s*#\s*include\s*"([^"]+)")re");
  std::vector<std::string> violations;
  int files = 0, includes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const fs::path rel = fs::relative(entry.path(), root);
    const std::string top = rel.begin()->string();
    if (top == "build" || top == "out" || top == ".git" || top[0] == '.' || !entry.is_regular_file()) continue;
    const std::string ext = entry.path().extension().string();
    if (ext != ".cc" && ext != ".h") continue;
    if (rel.string().find("node_modules") != std::string::npos) continue;
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      std::smatch m;
      if (!std::regex_search(line, m, include_line)) continue;
      ++includes;
      const std::string rule = Violation(rel.string(), m[1]);
      if (!rule.empty()) violations.push_back(rel.string() + ":" + std::to_string(n) + ": #include \"" + m[1].str() + "\": " + rule);
    }
  }
  EXPECT_GT(files, 100);
  EXPECT_GT(includes, 500);
  std::string report;
  for (const std::string& v : violations) report += v + "\n";
  EXPECT_TRUE(violations.empty()) << violations.size() << " include(s) across the layers:\n" << report;
}

// The rules can fail: each kind of crossing is refused.
TEST(LayeringTest, TheRulesRefuseEachKindOfCrossing) {
  EXPECT_NE(Violation("fusion_node/hypotheses.cc", "camera_node/ground_warp.h"), "");
  EXPECT_NE(Violation("fusion_node/hypotheses.cc", "common/dds.h"), "");
  EXPECT_NE(Violation("fusion_node/hypotheses.cc", "asparagus_msgs/msg/GroundTile.h"), "");
  EXPECT_NE(Violation("fusion_node/hypotheses.cc", "fusion_node/node/x.h"), "");
  EXPECT_NE(Violation("tracker_node/tools/x_main.cc", "fusion_node/hypotheses.h"), "");
  EXPECT_NE(Violation("common/geometry.cc", "sim/render.h"), "");
  EXPECT_NE(Violation("sim/render.cc", "camera_node/decode.h"), "");
  EXPECT_NE(Violation("sim/gige/sim_serve.cc", "camera_node/capture/x.h"), "");
  EXPECT_NE(Violation("camera_node/capture/x.cc", "recording/replay.h"), "");
  EXPECT_NE(Violation("camera_node/capture/x.cc", "common/dds.h"), "");
  EXPECT_NE(Violation("camera_node/camera_pipeline.cc", "common/frame_msgs.h"), "");
  EXPECT_NE(Violation("camera_node/camera_pipeline.cc", "recording/mcap.h"), "");
  EXPECT_EQ(Violation("camera_node/capture/frame_recording.cc", "recording/mcap.h"), "");
  EXPECT_NE(Violation("calib_node/node/calib_node_main.cc", "camera_node/x.h"), "");
  EXPECT_NE(Violation("deploy/monitor/monitor_main.cc", "fusion_node/test/sim_run.h"), "");
  EXPECT_NE(Violation("fusion_node/hypotheses.cc", "harness/sim_run.h"), "");
  EXPECT_NE(Violation("fusion_node/node/fusion_node_main.cc", "harness/sim_run.h"), "");
  EXPECT_NE(Violation("harness/sim_run.cc", "fusion_node/test/ray_scene.h"), "");
  EXPECT_EQ(Violation("fusion_node/node/fusion_node_main.cc", "common/dds.h"), "");
  EXPECT_EQ(Violation("tracker_node/tools/x_main.cc", "harness/sim_run.h"), "");
  EXPECT_EQ(Violation("calib_node/tools/x_main.cc", "camera_node/camera_node_config.pb.h"), "");
}

}  // namespace
