// The state files' common mechanics (common/state_file.h): a whole replacement from several parts,
// a failed one leaving the old file, the set-aside and the age.
#include "common/state_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using asparagus::testing::FileText;

TEST(CommonStateFileTest, ReplaceFileWritesEveryPartInOrderAndLeavesNoTemporaryFile) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state";
  const std::string big(3'000'000, 'x');  // more than one write(2) may take
  ASSERT_EQ(ReplaceFile(path, {"head", "", big, "tail"}, /*durable=*/false), "");
  EXPECT_EQ(FileText(path), "head" + big + "tail");
  ASSERT_EQ(ReplaceFile(path, {"second"}, /*durable=*/true), "");
  EXPECT_EQ(FileText(path), "second");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(CommonStateFileTest, AFailedReplacementNamesTheFileAndLeavesTheOldOne) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state";
  ASSERT_EQ(ReplaceFile(path, {"old"}, false), "");
  std::filesystem::create_symlink("/dev/full", path + ".tmp");
  EXPECT_EQ(ReplaceFile(path, {"new"}, false), path + ".tmp: No space left on device");
  EXPECT_EQ(FileText(path), "old");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp")) << "removed, so that a full disk gets its space back";
  EXPECT_EQ(ReplaceFile(dir.path() + "/missing/state", {"x"}, true),
            dir.path() + "/missing/state.tmp: No such file or directory");
}

TEST(CommonStateFileTest, SetAsideMovesTheFileToDotBadAndAgeIsTheLastWrite) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/state";
  EXPECT_FALSE(FileAgeSeconds(path));
  ASSERT_EQ(ReplaceFile(path, {"x"}, false), "");
  std::filesystem::last_write_time(path, std::filesystem::file_time_type::clock::now() - std::chrono::seconds(90));
  ASSERT_TRUE(FileAgeSeconds(path));
  EXPECT_NEAR(*FileAgeSeconds(path), 90, 5);
  ASSERT_EQ(SetAside(path), "");
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(FileText(path + ".bad"), "x");
  EXPECT_EQ(SetAside(path), path + ": cannot be moved to " + path + ".bad: No such file or directory");
}

}  // namespace
}  // namespace asparagus
