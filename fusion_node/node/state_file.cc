#include "fusion_node/node/state_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/state_file.h"

namespace asparagus::fusion {

LoadedState LoadState(const std::string& path, const std::vector<std::string>& camera_ids, double max_age_s) {
  LoadedState loaded;
  std::error_code ec;
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  if (!folder.empty()) std::filesystem::create_directories(folder, ec);
  std::ifstream in(path, std::ios::binary);
  if (!in) return loaded;  // none yet: a first start
  std::stringstream bytes;
  bytes << in.rdbuf();
  loaded.state = ParseRunState(bytes.str(), camera_ids, &loaded.problem);
  const std::optional<double> age_s = FileAgeSeconds(path);
  if (loaded.state && age_s && *age_s > max_age_s) {
    loaded.problem = "written " + std::to_string(static_cast<int64_t>(*age_s)) +
                     " s ago, more than state_max_age_s: of another run";
    loaded.state.reset();
  }
  if (loaded.state) return loaded;
  const std::string aside = SetAside(path);
  loaded.problem = path + ": " + loaded.problem + (aside.empty() ? "; set aside as " + path + ".bad" : "; " + aside);
  return loaded;
}

std::string WriteState(const std::string& path, const std::string& bytes) {
  return ReplaceFile(path, {bytes}, /*durable=*/false);
}

}  // namespace asparagus::fusion
