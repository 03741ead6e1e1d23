#include "calib_node/node/state_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/state_file.h"

namespace asparagus::calib {

std::optional<Calibration> LoadState(const std::string& path, const config::Rig& rig, std::string* problem) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) {
    *problem = path + ": cannot be read";
    return std::nullopt;
  }
  Result<Calibration> loaded = LoadCalibration(text.str(), path, rig);
  if (!loaded.ok()) {
    *problem = loaded.reason();
    return std::nullopt;
  }
  if (loaded.value().version == 0) {
    *problem = path + ": holds version 0 (the nominal calibration), not a solved one";
    return std::nullopt;
  }
  return loaded.value();
}

std::string Persist(const std::string& path, const Calibration& calibration) {
  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  return ReplaceFile(path, {SaveCalibration(calibration)}, /*durable=*/true);
}

}  // namespace asparagus::calib
