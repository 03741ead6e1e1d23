#include "tests/support/test_support.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace asparagus::testing {
namespace {

// A `sleep` whose one argument no other process on the machine has: this test's pid in its
// fraction.
TEST(PidOfTest, FindsTheProgramByItsWholePathOrItsLastComponentsWithItsFirstArguments) {
  const std::string argument = "60." + std::to_string(getpid());
  ChildProcess child({"/bin/sleep", argument});
  ASSERT_GT(child.pid(), 0);
  // The child's cmdline is its own once it has exec'd (until then it is this test's).
  ASSERT_TRUE(WaitUntil([&] { return PidOf("/bin/sleep", {argument}) > 0; }, std::chrono::milliseconds(10000)));
  EXPECT_EQ(PidOf("/bin/sleep", {argument}), child.pid());
  EXPECT_EQ(PidOf("sleep", {argument}), child.pid());
  EXPECT_EQ(PidOf("bin/sleep", {argument}), child.pid());
  EXPECT_EQ(PidOf("leep", {argument}), -1);  // not a whole path component
  EXPECT_EQ(PidOf("/usr/bin/sleep", {argument}), -1);  // another whole path
  EXPECT_EQ(PidOf("sleep", {argument + "1"}), -1);  // another argument (no other process has it)
  EXPECT_EQ(PidOf("sleep", {argument.substr(1)}), -1);
  EXPECT_EQ(PidOf("sleep", {argument, "1"}), -1);  // more arguments than it has
  child.Stop();
  EXPECT_EQ(PidOf("sleep", {argument}), -1);
}

// The parent of process `pid` (the fourth field of /proc/PID/stat; the name before it has no
// spaces here).
pid_t ParentOf(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string self, name, state;
  pid_t parent = -1;
  stat >> self >> name >> state >> parent;
  return parent;
}

// A process that names the program and its argument after arguments of its own (a wrapper) is
// not the program.
TEST(PidOfTest, AWrapperNamingTheProgramIsNotIt) {
  const std::string argument = "61." + std::to_string(getpid());
  // sh runs sleep as its child (two commands, so no exec): sh's cmdline,
  // "/bin/sh -c ... /bin/sleep ARG", ends as the program's does.
  const TempDir dir;  // for sh's "Killed" line
  ChildProcess wrapper({"/bin/sh", "-c", "\"$0\" \"$1\"; :", "/bin/sleep", argument}, dir.path() + "/sh.log");
  ASSERT_TRUE(WaitUntil([&] { return PidOf("/bin/sleep", {argument}) > 0; }, std::chrono::milliseconds(10000)));
  const pid_t program = PidOf("/bin/sleep", {argument});
  EXPECT_EQ(ParentOf(program), wrapper.pid());
  EXPECT_EQ(PidOf("sleep", {argument}), program);
  // The wrapper's own child ends, and the wrapper with it.
  EXPECT_EQ(::kill(program, SIGKILL), 0);
  int status = 0;
  EXPECT_TRUE(WaitUntil([&] { return !wrapper.Running(&status); }, std::chrono::milliseconds(10000)));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
}  // namespace asparagus::testing
