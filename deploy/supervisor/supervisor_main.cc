// supervisor CONFIG: runs the system described by a SupervisorConfig (.pbtxt) until its
// done_when_exits process exits or SIGINT / SIGTERM; prints the supervision summary at the end.
#include <cstdio>
#include <string>

#include "common/config.h"
#include "common/node_main.h"
#include "deploy/supervisor/supervisor.h"

int main(int argc, char** argv) {
  return asparagus::RunMain("supervisor", [&]() -> int {
    if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
      std::printf("usage: supervisor CONFIG.pbtxt\n  Runs the processes of a SupervisorConfig "
                  "(deploy/supervisor/supervisor_config.proto), restarting those that die, until its "
                  "done_when_exits process exits or SIGINT / SIGTERM.\n");
      return 0;
    }
    if (argc != 2 || argv[1][0] == '-') {
      std::fprintf(stderr, "usage: supervisor CONFIG.pbtxt\n");
      return 2;
    }
    auto config = asparagus::LoadConfig<asparagus::config::SupervisorConfig>(argv[1]);
    asparagus::deploy::Supervisor supervisor(std::move(config));
    const int code = supervisor.Run([] { return asparagus::ShutdownRequested(); });
    std::printf("Processes:\n%s", supervisor.Summary().c_str());
    return code;
  });
}
