#include "fusion_node/node/state_file.h"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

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
  const auto written = std::filesystem::last_write_time(path, ec);
  const double age_s = std::chrono::duration<double>(std::filesystem::file_time_type::clock::now() - written).count();
  if (loaded.state && !ec && age_s > max_age_s) {
    loaded.problem = "written " + std::to_string(static_cast<int64_t>(age_s)) +
                     " s ago, more than state_max_age_s: of another run";
    loaded.state.reset();
  }
  if (loaded.state) return loaded;
  const std::string bad = path + ".bad";
  loaded.problem = path + ": " + loaded.problem +
                   (std::rename(path.c_str(), bad.c_str()) == 0 ? "; set aside as " + bad
                                                                 : "; cannot be moved to " + bad + ": " + std::strerror(errno));
  return loaded;
}

std::string WriteState(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return tmp + ": " + std::strerror(errno);
  std::string problem;
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) problem = tmp + ": write: " + std::strerror(errno);
  if (std::fclose(f) != 0 && problem.empty()) problem = tmp + ": close: " + std::strerror(errno);
  if (problem.empty() && std::rename(tmp.c_str(), path.c_str()) != 0) problem = path + ": rename: " + std::strerror(errno);
  if (!problem.empty()) std::remove(tmp.c_str());
  return problem;
}

}  // namespace asparagus::fusion
