#include "tracker_node/node/checkpoint_file.h"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/state_file.h"
#include "tracker_node/tracker.h"

namespace asparagus::tracker {
namespace {

constexpr char kMagic[8] = {'A', 'S', 'P', 'T', 'R', 'C', 'K', '1'};
constexpr size_t kHeader = 16;

void PutSize(uint64_t n, char* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
}

uint64_t GetSize(const char* in) {
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<uint64_t>(static_cast<unsigned char>(in[i])) << (8 * i);
  return n;
}

}  // namespace

std::optional<proto::NodeCheckpoint> ReadCheckpoint(const std::string& path, std::string* problem) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  if (!in) {
    *problem = path + ": cannot be read";
    return std::nullopt;
  }
  const std::string text = bytes.str();
  if (text.size() < kHeader || std::memcmp(text.data(), kMagic, sizeof kMagic) != 0) {
    *problem = path + ": not a tracker checkpoint (no ASPTRCK1 header; " + std::to_string(text.size()) + " bytes)";
    return std::nullopt;
  }
  const uint64_t size = GetSize(text.data() + 8);
  if (text.size() - kHeader != size) {
    *problem = path + ": truncated or padded: " + std::to_string(text.size() - kHeader) + " payload bytes, the header says " +
               std::to_string(size);
    return std::nullopt;
  }
  proto::NodeCheckpoint checkpoint;
  if (!checkpoint.ParseFromArray(text.data() + kHeader, static_cast<int>(size))) {
    *problem = path + ": the payload does not parse as a tracker checkpoint";
    return std::nullopt;
  }
  if (checkpoint.format() != kCheckpointFormat) {
    *problem = path + ": format " + std::to_string(checkpoint.format()) + ", this tracker_node reads format " +
               std::to_string(kCheckpointFormat);
    return std::nullopt;
  }
  return checkpoint;
}

std::string WriteCheckpoint(const std::string& path, const proto::NodeCheckpoint& checkpoint, std::string* buffer) {
  if (!checkpoint.SerializeToString(buffer)) return path + ": the checkpoint does not serialize";
  char header[kHeader];
  std::memcpy(header, kMagic, sizeof kMagic);
  PutSize(buffer->size(), header + 8);
  return ReplaceFile(path, {std::string_view(header, kHeader), *buffer}, /*durable=*/false);
}

proto::HarvestTarget ToProto(const HarvestTarget& t) {
  proto::HarvestTarget p;
  p.set_trigger_stamp_ns(t.trigger_stamp_ns);
  p.set_track_id(t.track_id);
  p.set_decision(static_cast<int>(t.decision));
  for (int i = 0; i < 3; ++i) p.add_cut_point_rig(t.cut_point_rig[i]);
  for (int i = 0; i < 3; ++i) p.add_cut_point_field(t.cut_point_field[i]);
  p.set_stem_length_m(t.stem_length_m);
  p.set_stem_length_sigma_m(t.stem_length_sigma_m);
  for (int i = 0; i < 4; ++i) p.add_base_covariance_m2(t.base_covariance_m2.data()[i]);
  if (t.expected_at_cutter_ns) p.set_expected_at_cutter_ns(*t.expected_at_cutter_ns);
  p.set_uncertain(t.uncertain);
  p.set_reachable(t.reachable);
  return p;
}

HarvestTarget FromProto(const proto::HarvestTarget& p) {
  HarvestTarget t;
  t.trigger_stamp_ns = p.trigger_stamp_ns();
  t.track_id = p.track_id();
  t.decision = static_cast<Decision>(p.decision());
  for (int i = 0; i < 3 && i < p.cut_point_rig_size(); ++i) t.cut_point_rig[i] = p.cut_point_rig(i);
  for (int i = 0; i < 3 && i < p.cut_point_field_size(); ++i) t.cut_point_field[i] = p.cut_point_field(i);
  t.stem_length_m = p.stem_length_m();
  t.stem_length_sigma_m = p.stem_length_sigma_m();
  for (int i = 0; i < 4 && i < p.base_covariance_m2_size(); ++i) t.base_covariance_m2.data()[i] = p.base_covariance_m2(i);
  if (p.has_expected_at_cutter_ns()) t.expected_at_cutter_ns = p.expected_at_cutter_ns();
  t.uncertain = p.uncertain();
  t.reachable = p.reachable();
  return t;
}

LoadedCheckpoint RestoreTracker(const std::string& path, double max_age_s, TimeNs wall_now, Tracker* tracker) {
  std::error_code ec;
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  if (!folder.empty()) std::filesystem::create_directories(folder, ec);
  LoadedCheckpoint loaded;
  loaded.checkpoint = ReadCheckpoint(path, &loaded.problem);
  if (loaded.checkpoint) {
    const std::optional<double> age_s = FileAgeSeconds(path);
    if (age_s && *age_s > max_age_s) {
      loaded.problem = path + ": written " + std::to_string(static_cast<int64_t>(*age_s)) +
                       " s ago, more than checkpoint_max_age_s: of another run";
      loaded.checkpoint.reset();
    }
  }
  if (loaded.checkpoint) {
    try {
      tracker->Restore(loaded.checkpoint->tracker());
    } catch (const std::invalid_argument& e) {
      loaded.problem = path + ": " + e.what();
      loaded.checkpoint.reset();
    }
  }
  if (loaded.checkpoint || loaded.problem.empty()) return loaded;
  const std::string aside = SetAside(path);
  loaded.problem += aside.empty() ? "; set aside as " + path + ".bad" : "; " + aside;
  tracker->StartIdsAt(static_cast<uint64_t>(wall_now / 1'000'000) * 1000);
  return loaded;
}

CheckpointWriter::CheckpointWriter(std::string path, std::chrono::nanoseconds min_interval)
    : path_(std::move(path)), min_interval_(min_interval), thread_([this] { Loop(); }) {}

CheckpointWriter::~CheckpointWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void CheckpointWriter::Submit(proto::NodeCheckpoint checkpoint) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_) ++stats_.replaced;
    pending_ = std::move(checkpoint);
  }
  changed_.notify_all();
}

void CheckpointWriter::Flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  ++flushing_;
  changed_.notify_all();
  changed_.wait(lock, [&] { return !pending_ && !writing_; });
  --flushing_;
}

CheckpointWriter::Stats CheckpointWriter::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void CheckpointWriter::Loop() {
  std::string buffer;
  std::unique_lock<std::mutex> lock(mutex_);
  auto next_write = std::chrono::steady_clock::now();
  while (true) {
    changed_.wait(lock, [&] { return pending_ || stop_; });
    if (!pending_) return;  // stopped, and everything is written
    changed_.wait_until(lock, next_write, [&] { return stop_ || flushing_ > 0; });
    const proto::NodeCheckpoint checkpoint = std::move(*pending_);
    pending_.reset();
    writing_ = true;
    lock.unlock();
    const auto t0 = std::chrono::steady_clock::now();
    next_write = t0 + min_interval_;
    const std::string problem = WriteCheckpoint(path_, checkpoint, &buffer);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    lock.lock();
    writing_ = false;
    ++(problem.empty() ? stats_.written : stats_.failures);
    stats_.problem = problem;
    stats_.write_ms.Add(ms);
    changed_.notify_all();
  }
}


}  // namespace asparagus::tracker
