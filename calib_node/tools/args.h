// The command line of calib_node's tools: `--name VALUE` options, bare `--switch`es and (where a
// tool takes them) positional arguments. --help (or -h) prints the usage and exits 0; an unknown
// option, one without its value, or a value that is not a number exits 2 naming it.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace asparagus::calib::tools {

class Args {
 public:
  // `values`: the options that take a value; `switches`: those that take none.
  Args(int argc, char** argv, std::string tool, std::string usage, const std::set<std::string>& values,
       const std::set<std::string>& switches = {}, bool positional = false)
      : tool_(std::move(tool)), usage_(std::move(usage)) {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--help" || arg == "-h") {
        std::printf("%s", usage_.c_str());
        std::exit(0);
      }
      if (values.count(arg)) {
        if (i + 1 >= argc) Fail(arg + " needs a value");
        values_[arg] = argv[++i];
      } else if (switches.count(arg)) {
        switches_.insert(arg);
      } else if (positional && (arg.empty() || arg[0] != '-')) {
        positional_.push_back(arg);
      } else {
        Fail("unknown option " + arg);
      }
    }
  }

  // Prints "tool: problem" and the usage to stderr, exits 2.
  [[noreturn]] void Fail(const std::string& problem) const {
    std::fprintf(stderr, "%s: %s\n%s", tool_.c_str(), problem.c_str(), usage_.c_str());
    std::exit(2);
  }

  bool Has(const std::string& name) const { return values_.count(name) > 0 || switches_.count(name) > 0; }
  std::string Text(const std::string& name, const std::string& fallback = "") const {
    const auto it = values_.find(name);
    return it == values_.end() ? fallback : it->second;
  }
  double Number(const std::string& name, double fallback) const {
    return Has(name) ? ParseNumber(name, Text(name)) : fallback;
  }
  // Integers, or exit 2; each at least `min`.
  long Integer(const std::string& name, long fallback, long min) const {
    return Has(name) ? ParseInteger(name, Text(name), min) : fallback;
  }
  std::vector<long> Integers(const std::string& name, const std::string& fallback, long min) const {
    std::vector<long> out;
    const std::string text = Text(name, fallback);
    size_t start = 0;
    for (;;) {
      const size_t comma = text.find(',', start);
      out.push_back(ParseInteger(name, text.substr(start, comma - start), min));
      if (comma == std::string::npos) return out;
      start = comma + 1;
    }
  }
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  double ParseNumber(const std::string& name, const std::string& text) const {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0') Fail(name + ": '" + text + "' is not a number");
    return v;
  }
  long ParseInteger(const std::string& name, const std::string& text, long min) const {
    char* end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0') Fail(name + ": '" + text + "' is not an integer");
    if (v < min) Fail(name + ": " + text + " is below " + std::to_string(min));
    return v;
  }

  std::string tool_, usage_;
  std::map<std::string, std::string> values_;
  std::set<std::string> switches_;
  std::vector<std::string> positional_;
};

}  // namespace asparagus::calib::tools
