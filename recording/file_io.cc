#include "recording/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace asparagus::recording {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what, int error) {
  throw std::runtime_error(path + ": " + what + ": " + std::strerror(error));
}

}  // namespace

FileSink::FileSink(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) Fail(path, "cannot create", errno);
}

FileSink::~FileSink() {
  if (reserved_end_ > size_) {
    ::fallocate(fd_, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, static_cast<off_t>(size_),
                static_cast<off_t>(reserved_end_ - size_));
  }
  ::close(fd_);
}

void FileSink::Reserve(uint64_t size) {
  if (!can_reserve_ || size_ + size <= reserved_end_) return;
  if (::fallocate(fd_, FALLOC_FL_KEEP_SIZE, static_cast<off_t>(size_), static_cast<off_t>(size)) != 0) {
    if (errno == EOPNOTSUPP) {
      can_reserve_ = false;
      return;
    }
    Fail(path_, "cannot reserve " + std::to_string(size) + " bytes for the next chunk and the file's end (at " +
                    std::to_string(size_) + " bytes)",
         errno);
  }
  reserved_end_ = size_ + size;
}

void FileSink::Write(const uint8_t* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) Fail(path_, "cannot write (at " + std::to_string(size_) + " bytes)", errno);
    data += n;
    size -= static_cast<size_t>(n);
    size_ += static_cast<uint64_t>(n);
  }
}

void FileSink::Truncate(uint64_t size) {
  if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) Fail(path_, "cannot truncate", errno);
  if (::lseek(fd_, static_cast<off_t>(size), SEEK_SET) < 0) Fail(path_, "cannot seek", errno);
  size_ = size;
}

FileSource::FileSource(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) Fail(path, "cannot open", errno);
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    const int error = errno;
    ::close(fd_);
    Fail(path, "cannot stat", error);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw std::runtime_error(path + ": not a regular file");
  }
  size_ = static_cast<uint64_t>(st.st_size);
}

FileSource::~FileSource() { ::close(fd_); }

void FileSource::Read(uint64_t offset, size_t size, uint8_t* out) const {
  while (size > 0) {
    const ssize_t n = ::pread(fd_, out, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) Fail(path_, "cannot read at " + std::to_string(offset), errno);
    if (n == 0) throw std::runtime_error(path_ + ": the file shrank while it was read (at " + std::to_string(offset) + ")");
    out += n;
    offset += static_cast<uint64_t>(n);
    size -= static_cast<size_t>(n);
  }
}

}  // namespace asparagus::recording
