// The config_check tool: a bad file exits with code 2 and names the field; every configuration
// shipped in deploy/config/ is valid.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace {

struct Result {
  int exit_code = -1;
  std::string output;
};

Result RunConfigCheck(const std::string& args) {
  Result r;
  FILE* pipe = popen((std::string(CONFIG_CHECK_BINARY) + " " + args + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(ConfigCheckTest, BadRigExitsWithCode2AndNamesEveryProblem) {
  const std::string file = ASPARAGUS_SOURCE_DIR "/tests/data/bad_rig.pbtxt";
  const Result r = RunConfigCheck("rig " + file);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(file + ":8:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("camera[0].intrinsics.fx_px: must be > 0, got -600"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cutter: required field is missing"), std::string::npos) << r.output;
}

TEST(ConfigCheckTest, MissingFileExitsWithCode2) {
  const Result r = RunConfigCheck("rig /nonexistent.pbtxt");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cannot open"), std::string::npos) << r.output;
}

TEST(ConfigCheckTest, ShippedConfigurationsAreValid) {
  const std::filesystem::path dir = ASPARAGUS_SOURCE_DIR "/deploy/config";
  int checked = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.path().extension() != ".pbtxt") continue;
    // File names say their kind: rig*.pbtxt or <node>*.pbtxt.
    const std::string name = entry.path().filename().string();
    std::string kind;
    for (const char* k : {"rig", "camera_node", "fusion_node", "tracker_node", "calib_node"}) {
      if (name.rfind(k, 0) == 0) kind = k;
    }
    ASSERT_FALSE(kind.empty()) << name << " does not start with its kind";
    const Result r = RunConfigCheck(kind + " " + entry.path().string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    ++checked;
  }
  EXPECT_GE(checked, 5) << "deploy/config should ship a rig and one config per node";
}

}  // namespace
