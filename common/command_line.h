// The command line of every command: `--name VALUE` (or `--name=VALUE`) options, bare `--switch`es and (where a command
// takes them) positional arguments, and RunCommand, the main around them: --help (or -h) prints the
// usage and exits 0; an unknown option, one without its value, or a value that is not a number
// exits 2 naming the option, with the usage.
#pragma once

#include <climits>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/node_main.h"

namespace asparagus {

// A bad command line; the message names the option.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a command accepts.
struct CommandSpec {
  CommandSpec(std::set<std::string> values, std::set<std::string> switches = {}, bool positional = false)
      : values(std::move(values)), switches(std::move(switches)), positional(positional) {}
  std::set<std::string> values;    // options that take a value: "--rate"
  std::set<std::string> switches;  // options that take none: "--loop"
  bool positional = false;         // bare arguments allowed
};

class CommandLine {
 public:
  // Throws UsageError on an unknown option, a lone trailing option that needs a value, or a
  // positional argument the command does not take. --help / -h is not an option here (RunCommand).
  CommandLine(int argc, const char* const* argv, const CommandSpec& spec);

  bool Has(const std::string& name) const { return values_.count(name) > 0 || switches_.count(name) > 0; }
  // The option's last value, or `fallback`.
  std::string Text(const std::string& name, const std::string& fallback = "") const;
  // Every value of an option given several times, in order.
  std::vector<std::string> All(const std::string& name) const;
  // The value, or UsageError "NAME is required".
  std::string Required(const std::string& name) const;
  // A finite number (the whole value), at least `min`; UsageError naming the option otherwise.
  double Number(const std::string& name, double fallback, double min = -HUGE_VAL) const;
  long Integer(const std::string& name, long fallback, long min = LONG_MIN) const;
  // "1,2,3" (the option's value, or `fallback`), each an integer at least `min`.
  std::vector<long> Integers(const std::string& name, const std::string& fallback, long min = LONG_MIN) const;
  const std::vector<std::string>& positional() const { return positional_; }

  // `text` as a number / an integer (at least `min`) for option `name`, or UsageError naming it.
  static double ParseNumber(const std::string& name, const std::string& text, double min = -HUGE_VAL);
  static long ParseInteger(const std::string& name, const std::string& text, long min = LONG_MIN);

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::set<std::string> switches_;
  std::vector<std::string> positional_;
};

// "a,b,,c" -> {"a", "b", "c"}.
std::vector<std::string> SplitList(const std::string& text);
// --profiles A.xml,B.xml (required) and --domain N (0..232, default 0); throws UsageError.
void ParseDdsOptions(const CommandLine& c, std::vector<std::string>* profiles, uint32_t* domain);
// True when --help or -h is among the arguments.
bool HelpRequested(int argc, const char* const* argv);

// A command's main: RunMain (exceptions become exit codes) around `parse(CommandLine)`, whose
// UsageError prints "program: problem" and the usage (exit 2), then `run(parsed)`. --help or -h
// anywhere prints the usage (exit 0) and parses nothing.
template <class Parse, class Run>
int RunCommand(const char* program, int argc, char** argv, const CommandSpec& spec, const char* usage, Parse parse,
               Run run) {
  using Args = std::invoke_result_t<Parse, const CommandLine&>;
  return RunMain(program, [&]() -> int {
    if (HelpRequested(argc, argv)) {
      std::printf("%s", usage);
      return 0;
    }
    std::optional<Args> args;
    try {
      args.emplace(parse(CommandLine(argc, argv, spec)));
    } catch (const UsageError& e) {
      std::fprintf(stderr, "%s: %s\n%s", program, e.what(), usage);
      return 2;
    }
    return run(*args);
  });
}

}  // namespace asparagus
