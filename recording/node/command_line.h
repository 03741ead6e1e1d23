// The command lines of recorder and replay: --name VALUE options, --flag switches, positional
// arguments; a bad one is a UsageError, which the commands report with their usage (exit code 2).
#pragma once

#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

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

}  // namespace asparagus::recording
