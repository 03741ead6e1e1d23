// calib_node's state file (state_file.h): a round trip, and the faults of issue 34 (a full disk,
// a read-only folder, a folder that is a file), each of which must name the problem and leave the
// last good calibration loadable.
#include "calib_node/node/state_file.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "calib_node/test/synthetic.h"
#include "tests/support/test_support.h"

namespace asparagus::calib {
namespace {

Calibration Version(uint32_t version) {
  Calibration c = NominalCalibration(test::TrueRig());
  c.version = version;
  return c;
}

uint32_t LoadedVersion(const std::string& path) {
  std::string problem;
  const auto loaded = LoadState(path, test::TrueRig(), &problem);
  EXPECT_EQ(problem, "");
  return loaded ? loaded->version : 0;
}

TEST(StateFileTest, PersistedCalibrationLoadsBackInAFolderItCreates) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/new/state.pbtxt";
  EXPECT_EQ(Persist(path, Version(3)), "");
  EXPECT_EQ(LoadedVersion(path), 3u);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  // Absent: nothing, and no problem.
  std::string problem;
  EXPECT_FALSE(LoadState(dir.path() + "/none.pbtxt", test::TrueRig(), &problem).has_value());
  EXPECT_EQ(problem, "");
  // Version 0 is refused.
  EXPECT_EQ(Persist(path, Version(0)), "");
  EXPECT_FALSE(LoadState(path, test::TrueRig(), &problem).has_value());
  EXPECT_EQ(problem, path + ": holds version 0 (the nominal calibration), not a solved one");
}

TEST(StateFileTest, AFullDiskNamesTheProblemAndKeepsTheLastGoodState) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state.pbtxt";
  ASSERT_EQ(Persist(path, Version(1)), "");
  // The temporary file on a device that is always full.
  std::filesystem::create_symlink("/dev/full", path + ".tmp");
  EXPECT_EQ(Persist(path, Version(2)), path + ".tmp: No space left on device");
  EXPECT_EQ(LoadedVersion(path), 1u);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(path + ".tmp")));
}

TEST(StateFileTest, AFolderThatIsAFileNamesTheProblem) {
  testing::TempDir dir;
  const std::string file = dir.Write("plain", "x");
  EXPECT_EQ(Persist(file + "/state.pbtxt", Version(1)), file + "/state.pbtxt.tmp: Not a directory");
}

// In a child with a mount namespace of its own (root can write anywhere else): the folder
// bind-mounted read-only over itself. Exit code 0: as expected; 77: no mount namespace here.
TEST(StateFileTest, AReadOnlyFolderNamesTheProblemAndKeepsTheLastGoodState) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state.pbtxt";
  ASSERT_EQ(Persist(path, Version(1)), "");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (unshare(CLONE_NEWNS) != 0 || mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
        mount(dir.path().c_str(), dir.path().c_str(), nullptr, MS_BIND, nullptr) != 0 ||
        mount(nullptr, dir.path().c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr) != 0) {
      _exit(77);
    }
    const std::string problem = Persist(path, Version(2));
    std::string load_problem;
    const auto loaded = LoadState(path, test::TrueRig(), &load_problem);
    const bool ok = problem == path + ".tmp: Read-only file system" && loaded && loaded->version == 1;
    if (!ok) fprintf(stderr, "persist: '%s'; load: '%s'\n", problem.c_str(), load_problem.c_str());
    _exit(ok ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no mount namespace for a read-only folder here";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(LoadedVersion(path), 1u);
}

}  // namespace
}  // namespace asparagus::calib
