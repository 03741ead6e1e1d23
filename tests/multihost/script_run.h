// Runs deploy/run_multihost.sh as the multi-host tests do: its output kept, and written beside the
// run's folder (DIR.log) for a failure to be read afterwards.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace asparagus::testing {

struct ScriptOutput {
  int exit_code = -1;
  std::string output;  // stdout and stderr; "popen failed: ..." when the shell did not start
  double seconds = 0;
};

// `bash deploy/run_multihost.sh --build BUILD --out DIR OPTIONS` of this build and source tree.
ScriptOutput RunMultihostScript(const std::string& options, const std::filesystem::path& dir);

// The last `lines` lines of `text`.
std::string Tail(const std::string& text, size_t lines);

}  // namespace asparagus::testing
