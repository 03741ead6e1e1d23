#include "tests/multihost/script_run.h"

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <fstream>

namespace asparagus::testing {

ScriptOutput RunMultihostScript(const std::string& options, const std::filesystem::path& dir) {
  const std::string command = std::string("bash ") + ASPARAGUS_SOURCE_DIR + "/deploy/run_multihost.sh --build " +
                              ASPARAGUS_BUILD_DIR + " --out " + dir.string() + " " + options + " 2>&1";
  ScriptOutput run;
  const auto start = std::chrono::steady_clock::now();
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    run.output = "popen failed: " + command;
    return run;
  }
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) run.output += buffer;
  const int status = pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ofstream(dir.string() + ".log") << command << "\n" << run.output;
  return run;
}

std::string Tail(const std::string& text, size_t lines) {
  size_t pos = text.size();
  for (size_t n = 0; n <= lines && pos != std::string::npos && pos > 0; ++n) pos = text.rfind('\n', pos - 1);
  return pos == std::string::npos ? text : text.substr(pos + 1);
}

}  // namespace asparagus::testing
