#include "calib_node/node/state_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace asparagus::calib {
namespace {

// Writes all of `text` to fd; the problem, or empty.
std::string WriteAll(int fd, const std::string& text, const std::string& path) {
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return path + ": " + std::strerror(n == 0 ? ENOSPC : errno);
    written += static_cast<size_t>(n);
  }
  return "";
}

}  // namespace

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
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + std::strerror(errno);
  std::string problem = WriteAll(fd, SaveCalibration(calibration), tmp);
  if (problem.empty() && ::fsync(fd) != 0) problem = tmp + ": fsync: " + std::strerror(errno);
  ::close(fd);
  if (problem.empty() && std::rename(tmp.c_str(), path.c_str()) != 0) problem = path + ": rename: " + std::strerror(errno);
  if (!problem.empty()) ::unlink(tmp.c_str());  // a full disk gets its space back
  return problem;
}

}  // namespace asparagus::calib
