// What fusion_node's commands share: the main around parsing and running (usage on --help, exit 2
// naming a bad option, exit 1 when the run fails) and the parsing of numeric option values.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

namespace asparagus::fusion::tools {

// `value` as a whole integer; std::invalid_argument naming `option` otherwise.
inline long IntegerValue(const std::string& option, const std::string& value) {
  char* end = nullptr;
  const long n = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0') throw std::invalid_argument(option + ": expected an integer, got '" + value + "'");
  return n;
}

// `value` as a number; std::invalid_argument naming `option` otherwise.
inline double NumberValue(const std::string& option, const std::string& value) {
  char* end = nullptr;
  const double x = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0') throw std::invalid_argument(option + ": expected a number, got '" + value + "'");
  return x;
}

// --help or -h anywhere: prints `usage`, 0. Otherwise `parse()` (its exception: "program: what"
// and the usage on stderr, 2), then `run(args)` (its exception: "program: what", 1).
template <class Parse, class Run>
int ToolMain(const char* program, int argc, char** argv, const char* usage, Parse parse, Run run) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") return std::printf("%s", usage), 0;
  }
  decltype(parse()) args;
  try {
    args = parse();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n%s", program, e.what(), usage);
    return 2;
  }
  try {
    return run(std::move(args));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
}

}  // namespace asparagus::fusion::tools
