#include "common/command_line.h"

#include <cerrno>
#include <cstdlib>
#include <sstream>

namespace asparagus {

CommandLine::CommandLine(int argc, const char* const* argv, const CommandSpec& spec) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const size_t eq = arg.rfind("--", 0) == 0 ? arg.find('=') : std::string::npos;
    if (eq != std::string::npos) {  // --name=VALUE
      const std::string name = arg.substr(0, eq);
      if (spec.switches.count(name)) throw UsageError(name + " takes no value");
      if (!spec.values.count(name)) throw UsageError("unknown option " + name);
      values_[name].push_back(arg.substr(eq + 1));
    } else if (spec.values.count(arg)) {
      if (i + 1 >= argc) throw UsageError(arg + " needs a value");
      values_[arg].push_back(argv[++i]);
    } else if (spec.switches.count(arg)) {
      switches_.insert(arg);
    } else if (!arg.empty() && arg[0] == '-') {
      throw UsageError("unknown option " + arg);
    } else if (spec.positional) {
      positional_.push_back(arg);
    } else {
      throw UsageError("unexpected argument '" + arg + "'");
    }
  }
}

std::string CommandLine::Text(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second.back();
}

std::vector<std::string> CommandLine::All(const std::string& name) const {
  const auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

std::string CommandLine::Required(const std::string& name) const {
  if (!values_.count(name)) throw UsageError(name + " is required");
  return Text(name);
}

double CommandLine::Number(const std::string& name, double fallback, double min) const {
  return values_.count(name) ? ParseNumber(name, Text(name), min) : fallback;
}

long CommandLine::Integer(const std::string& name, long fallback, long min) const {
  return values_.count(name) ? ParseInteger(name, Text(name), min) : fallback;
}

std::vector<long> CommandLine::Integers(const std::string& name, const std::string& fallback, long min) const {
  std::vector<long> out;
  const std::string text = Text(name, fallback);
  for (size_t start = 0;;) {
    const size_t comma = text.find(',', start);
    out.push_back(ParseInteger(name, text.substr(start, comma - start), min));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

double CommandLine::ParseNumber(const std::string& name, const std::string& text, double min) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) throw UsageError(name + " needs a number, got '" + text + "'");
  if (v < min) {
    std::ostringstream m;
    m << name << " must be >= " << min << ", got " << text;
    throw UsageError(m.str());
  }
  return v;
}

long CommandLine::ParseInteger(const std::string& name, const std::string& text, long min) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE) throw UsageError(name + " needs an integer, got '" + text + "'");
  if (v < min) throw UsageError(name + " must be >= " + std::to_string(min) + ", got " + text);
  return v;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

void ParseDdsOptions(const CommandLine& c, std::vector<std::string>* profiles, uint32_t* domain) {
  *profiles = SplitList(c.Required("--profiles"));
  const long d = c.Integer("--domain", 0, 0);
  if (d > 232) throw UsageError("--domain must be 0..232, got " + c.Text("--domain"));
  *domain = static_cast<uint32_t>(d);
}

bool HelpRequested(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") return true;
  }
  return false;
}

}  // namespace asparagus
