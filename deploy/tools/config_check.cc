// Checks a configuration file before it is deployed: `config_check KIND FILE`, KIND one of rig,
// camera_node, fusion_node, tracker_node, calib_node; a node config's rig_file is checked too. Or a
// dataset folder before a run: `config_check dataset DIR` (docs/DATASET_FORMAT.md, sim::CheckDataset).
// Exit 0 when valid, 2 with every problem listed when not.
#include <cstdio>
#include <string>

#include "calib_node/calib_node_config.pb.h"
#include "camera_node/camera_node_config.pb.h"
#include "common/config.h"
#include "common/node_main.h"
#include "common/rig.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "sim/dataset.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace {

template <class T>
int CheckNode(const std::string& path) {
  const T config = asparagus::LoadConfig<T>(path);
  asparagus::LoadRig(asparagus::ResolveConfigPath(path, config.rig_file()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return asparagus::RunMain("config_check", [&]() -> int {
    const char* usage = "usage: config_check rig|camera_node|fusion_node|tracker_node|calib_node FILE\n"
                        "       config_check dataset DIR\n";
    if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
      std::printf("%s", usage);
      return 0;
    }
    if (argc != 3) {
      std::fprintf(stderr, "%s", usage);
      return 2;
    }
    const std::string kind = argv[1], path = argv[2];
    if (kind == "rig") asparagus::LoadRig(path);
    else if (kind == "camera_node") CheckNode<asparagus::config::CameraNodeConfig>(path);
    else if (kind == "fusion_node") CheckNode<asparagus::config::FusionNodeConfig>(path);
    else if (kind == "tracker_node") CheckNode<asparagus::config::TrackerNodeConfig>(path);
    else if (kind == "calib_node") CheckNode<asparagus::config::CalibNodeConfig>(path);
    else if (kind == "dataset") asparagus::sim::CheckDataset(path);
    else {
      std::fprintf(stderr, "config_check: unknown kind '%s'\n", kind.c_str());
      return 2;
    }
    std::printf("%s: valid %s configuration\n", path.c_str(), kind.c_str());
    return 0;
  });
}
