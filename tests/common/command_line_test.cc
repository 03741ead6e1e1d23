// The one command line of every command (common/command_line.h): options, switches, positionals,
// numbers naming the option, and RunCommand's exit codes (--help 0, a bad option 2 with the usage).
#include "common/command_line.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace asparagus {
namespace {

// argv for `args`, with a program name in front.
struct Argv {
  explicit Argv(std::vector<std::string> args) : strings(std::move(args)) {
    strings.insert(strings.begin(), "cmd");
    for (std::string& s : strings) pointers.push_back(s.data());
  }
  int argc() const { return static_cast<int>(pointers.size()); }
  char** argv() { return pointers.data(); }
  std::vector<std::string> strings;
  std::vector<char*> pointers;
};

const CommandSpec kSpec{{"--rate", "--seeds", "--profiles", "--domain"}, {"--loop"}, false};

std::string UsageProblem(std::vector<std::string> args, const CommandSpec& spec = kSpec) {
  Argv a(std::move(args));
  try {
    CommandLine c(a.argc(), a.argv(), spec);
    c.Number("--rate", 1, 0);
    c.Integers("--seeds", "1", 0);
    std::vector<std::string> profiles;
    uint32_t domain = 0;
    if (c.Has("--profiles")) ParseDdsOptions(c, &profiles, &domain);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(CommandLineTest, ReadsValuesSwitchesAndPositionals) {
  Argv a({"--rate", "2.5", "--loop", "file.mcap", "--seeds", "3,4", "--rate", "-0.5"});
  const CommandLine c(a.argc(), a.argv(), {{"--rate", "--seeds"}, {"--loop"}, true});
  EXPECT_TRUE(c.Has("--loop"));
  EXPECT_FALSE(c.Has("--domain"));
  EXPECT_DOUBLE_EQ(c.Number("--rate", 1), -0.5);  // the last value counts
  EXPECT_EQ(c.All("--rate"), (std::vector<std::string>{"2.5", "-0.5"}));
  EXPECT_EQ(c.Integers("--seeds", "1"), (std::vector<long>{3, 4}));
  EXPECT_EQ(c.Integer("--domain", 7), 7);
  EXPECT_EQ(c.Text("--domain", "x"), "x");
  EXPECT_EQ(c.positional(), std::vector<std::string>{"file.mcap"});
}

TEST(CommandLineTest, AValueMayFollowItsNameAfterAnEqualsSign) {
  Argv a({"--rate=2.5", "--seeds", "3", "--seeds=4,5", "--rate=", "--loop"});
  const CommandLine c(a.argc(), a.argv(), kSpec);
  EXPECT_EQ(c.All("--rate"), (std::vector<std::string>{"2.5", ""}));
  EXPECT_EQ(c.All("--seeds"), (std::vector<std::string>{"3", "4,5"}));
  EXPECT_EQ(UsageProblem({"--loop=1"}), "--loop takes no value");
  EXPECT_EQ(UsageProblem({"--speed=2"}), "unknown option --speed");
  EXPECT_EQ(UsageProblem({"--rate=fast"}), "--rate needs a number, got 'fast'");
}

TEST(CommandLineTest, NamesEachBadOption) {
  EXPECT_EQ(UsageProblem({"--frobnicate"}), "unknown option --frobnicate");
  EXPECT_EQ(UsageProblem({"--loop", "--rate"}), "--rate needs a value");
  EXPECT_EQ(UsageProblem({"--rate", "fast"}), "--rate needs a number, got 'fast'");
  EXPECT_EQ(UsageProblem({"--rate", "2x"}), "--rate needs a number, got '2x'");
  EXPECT_EQ(UsageProblem({"--rate", "inf"}), "--rate needs a number, got 'inf'");
  EXPECT_EQ(UsageProblem({"--rate", "-1"}), "--rate must be >= 0, got -1");
  EXPECT_EQ(UsageProblem({"--seeds", "1,two"}), "--seeds needs an integer, got 'two'");
  EXPECT_EQ(UsageProblem({"--seeds", "1,"}), "--seeds needs an integer, got ''");
  EXPECT_EQ(UsageProblem({"--seeds", "-2"}), "--seeds must be >= 0, got -2");
  EXPECT_EQ(UsageProblem({"stray"}), "unexpected argument 'stray'");
  EXPECT_EQ(UsageProblem({"--profiles", "a.xml", "--domain", "233"}), "--domain must be 0..232, got 233");
  EXPECT_EQ(UsageProblem({"--domain", "1"}, kSpec), "");
}

TEST(CommandLineTest, RequiredAndDdsOptions) {
  Argv a({"--profiles", "a.xml,,b.xml", "--domain", "12"});
  const CommandLine c(a.argc(), a.argv(), kSpec);
  std::vector<std::string> profiles;
  uint32_t domain = 0;
  ParseDdsOptions(c, &profiles, &domain);
  EXPECT_EQ(profiles, (std::vector<std::string>{"a.xml", "b.xml"}));
  EXPECT_EQ(domain, 12u);
  try {
    c.Required("--rate");
    FAIL() << "a missing required option was accepted";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--rate is required");
  }
}

int RunWith(std::vector<std::string> args, std::string* out, std::string* err) {
  Argv a(std::move(args));
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  const int code = RunCommand("cmd", a.argc(), a.argv(), kSpec, "usage: cmd [--rate R]\n",
                              [](const CommandLine& c) { return c.Number("--rate", 1, 0); },
                              [](double rate) -> int {
                                if (rate > 10) throw std::runtime_error("too fast");
                                return rate > 5 ? 3 : 0;
                              });
  *out = ::testing::internal::GetCapturedStdout();
  *err = ::testing::internal::GetCapturedStderr();
  return code;
}

TEST(CommandLineTest, RunCommandExitCodes) {
  std::string out, err;
  EXPECT_EQ(RunWith({"--frobnicate", "--help"}, &out, &err), 0);
  EXPECT_EQ(out, "usage: cmd [--rate R]\n");
  EXPECT_EQ(RunWith({"--frobnicate"}, &out, &err), 2);
  EXPECT_EQ(err, "cmd: unknown option --frobnicate\nusage: cmd [--rate R]\n");
  EXPECT_EQ(RunWith({"--rate"}, &out, &err), 2);
  EXPECT_EQ(err, "cmd: --rate needs a value\nusage: cmd [--rate R]\n");
  EXPECT_EQ(RunWith({"--rate", "6"}, &out, &err), 3);  // the run's own exit code
  EXPECT_EQ(RunWith({"--rate", "11"}, &out, &err), 1);  // the run's exception
  EXPECT_EQ(err, "cmd: too fast\n");
}

}  // namespace
}  // namespace asparagus
