// The command lines of recorder and replay: --name VALUE options, --flag switches, positional
// arguments; a bad one is a UsageError, which the commands report with their usage (exit code 2).
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/node_main.h"

namespace asparagus::recording {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CommandLine {
  std::map<std::string, std::string> values;  // "--rate" -> "2"
  std::set<std::string> flags;                // "--loop"
  std::vector<std::string> positional;
  bool help = false;  // --help or -h
};

CommandLine ParseCommandLine(int argc, char** argv, const std::set<std::string>& with_value,
                             const std::set<std::string>& flags);
// The option's number, >= min; throws UsageError naming the option.
double ParseNumber(const CommandLine& c, const std::string& option, double fallback, double min);
// "a,b,,c" -> {"a", "b", "c"}.
std::vector<std::string> SplitList(const std::string& text);
// --profiles A.xml,B.xml (required) and --domain N (0..232, default 0); throws UsageError.
void ParseDdsOptions(const CommandLine& c, std::vector<std::string>* profiles, uint32_t* domain);

// A command's main: RunMain around parsing argv (`--help` prints `usage`, exit 0; a UsageError
// prints it with the problem, exit 2) into Args by `parse`, then `run(args)`.
template <class Args, class Parse, class Run>
int RunCommand(const char* program, int argc, char** argv, const std::set<std::string>& with_value,
               const std::set<std::string>& flags, const char* usage, Parse parse, Run run) {
  return RunMain(program, [&]() -> int {
    Args args;
    try {
      const CommandLine c = ParseCommandLine(argc, argv, with_value, flags);
      if (c.help) {
        std::printf("%s", usage);
        return 0;
      }
      args = parse(c);
    } catch (const UsageError& e) {
      std::fprintf(stderr, "%s: %s\n%s", program, e.what(), usage);
      return 2;
    }
    return run(args);
  });
}

}  // namespace asparagus::recording
