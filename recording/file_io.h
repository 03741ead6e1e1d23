// Files as the byte sink and source of recording/mcap.h: unbuffered write(2) and pread(2), so
// every record group the writer hands over is in the kernel when Write returns (a killed recorder
// loses only its open chunk).
#pragma once

#include <string>

#include "recording/mcap.h"

namespace asparagus::recording {

class FileSink : public mcap::ByteSink {
 public:
  // Creates or empties `path`; throws std::runtime_error naming it and the reason.
  explicit FileSink(const std::string& path);
  ~FileSink() override;
  FileSink(const FileSink&) = delete;
  FileSink& operator=(const FileSink&) = delete;

  // Errors name the file, the system's reason ("No space left on device") and the size reached.
  void Write(const uint8_t* data, size_t size) override;
  void Truncate(uint64_t size) override;
  // Allocates the bytes past the end of the file (fallocate, keeping its size); a file system
  // without fallocate reserves nothing. The destructor frees what is left unused.
  void Reserve(uint64_t size) override;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
  uint64_t reserved_end_ = 0;
  bool can_reserve_ = true;
};

class FileSource : public mcap::ByteSource {
 public:
  // Opens `path` for reading; throws std::runtime_error naming it and the reason.
  explicit FileSource(const std::string& path);
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  uint64_t Size() const override { return size_; }
  void Read(uint64_t offset, size_t size, uint8_t* out) const override;

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

}  // namespace asparagus::recording
