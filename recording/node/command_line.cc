#include "recording/node/command_line.h"

#include <cmath>
#include <sstream>

namespace asparagus::recording {

CommandLine ParseCommandLine(int argc, char** argv, const std::set<std::string>& with_value,
                             const std::set<std::string>& flags) {
  CommandLine c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      c.help = true;
    } else if (with_value.count(a)) {
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      c.values[a] = argv[++i];
    } else if (flags.count(a)) {
      c.flags.insert(a);
    } else if (a.rfind("-", 0) == 0) {
      throw UsageError("unknown option " + a);
    } else {
      c.positional.push_back(a);
    }
  }
  return c;
}

double ParseNumber(const CommandLine& c, const std::string& option, double fallback, double min) {
  const auto it = c.values.find(option);
  if (it == c.values.end()) return fallback;
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(it->second, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != it->second.size() || !std::isfinite(v)) {
    throw UsageError(option + " needs a number, got '" + it->second + "'");
  }
  if (v < min) throw UsageError(option + " must be >= " + std::to_string(min) + ", got " + it->second);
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
  if (!c.values.count("--profiles")) throw UsageError("--profiles is required");
  *profiles = SplitList(c.values.at("--profiles"));
  *domain = static_cast<uint32_t>(ParseNumber(c, "--domain", 0, 0));
  if (*domain > 232) throw UsageError("--domain must be 0..232");
}

}  // namespace asparagus::recording
