#include "common/state_file.h"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

namespace asparagus {
namespace {

// Writes every byte of `parts` to fd; the problem, or empty.
std::string WriteAll(int fd, std::initializer_list<std::string_view> parts, const std::string& name) {
  std::vector<iovec> left;
  for (std::string_view p : parts) {
    if (!p.empty()) left.push_back({const_cast<char*>(p.data()), p.size()});
  }
  size_t first = 0;
  while (first < left.size()) {
    const ssize_t n = ::writev(fd, left.data() + first, static_cast<int>(left.size() - first));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return name + ": " + std::strerror(n == 0 ? ENOSPC : errno);
    for (size_t done = static_cast<size_t>(n); done > 0;) {  // skip what went out
      const size_t step = std::min(done, left[first].iov_len);
      left[first].iov_base = static_cast<char*>(left[first].iov_base) + step;
      left[first].iov_len -= step;
      done -= step;
      if (left[first].iov_len == 0) ++first;
    }
  }
  return "";
}

}  // namespace

std::string ReplaceFile(const std::string& path, std::initializer_list<std::string_view> parts, bool durable) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + std::strerror(errno);
  std::string problem = WriteAll(fd, parts, tmp);
  if (problem.empty() && durable && ::fsync(fd) != 0) problem = tmp + ": fsync: " + std::strerror(errno);
  if (::close(fd) != 0 && problem.empty()) problem = tmp + ": close: " + std::strerror(errno);
  if (problem.empty() && std::rename(tmp.c_str(), path.c_str()) != 0) problem = path + ": rename: " + std::strerror(errno);
  if (!problem.empty()) ::unlink(tmp.c_str());
  return problem;
}

std::string SetAside(const std::string& path) {
  const std::string bad = path + ".bad";
  if (std::rename(path.c_str(), bad.c_str()) != 0) return path + ": cannot be moved to " + bad + ": " + std::strerror(errno);
  return "";
}

std::optional<double> FileAgeSeconds(const std::string& path) {
  std::error_code ec;
  const auto written = std::filesystem::last_write_time(path, ec);
  if (ec) return std::nullopt;
  return std::chrono::duration<double>(std::filesystem::file_time_type::clock::now() - written).count();
}

}  // namespace asparagus
