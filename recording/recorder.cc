#include "recording/recorder.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace asparagus::recording {

namespace {
constexpr uint64_t kMessageRecordOverhead = 9 + 22;  // opcode, length, channel, sequence, two stamps

uint64_t QueuedBytes(const RecordedSample& s) { return s.serialize ? s.deferred_bytes : s.bytes.size(); }

std::map<std::string, std::string> Metadata(const TopicToRecord& t) {
  return t.metadata.empty() ? ToMetadata(t.channel) : t.metadata;
}
}  // namespace

bool TopicMatches(const std::vector<std::string>& patterns, const std::string& topic) {
  for (const std::string& p : patterns) {
    if (!p.empty() && p.back() == '*' ? topic.compare(0, p.size() - 1, p, 0, p.size() - 1) == 0 : topic == p) return true;
  }
  return false;
}

std::string SplitFileName(const std::string& path, bool split, int index) {
  if (!split) return path;
  const size_t slash = path.rfind('/');
  size_t dot = path.rfind('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) dot = path.size();
  char number[16];
  std::snprintf(number, sizeof number, "_%03d", index);
  return path.substr(0, dot) + number + path.substr(dot);
}

int FirstFreeIndex(const std::string& path, bool* split, const std::function<bool(const std::string&)>& exists) {
  if (!*split && !exists(path)) return 0;
  int index = *split ? 0 : 1;  // an unsplit file that exists is the recording's file 0
  *split = true;
  while (exists(SplitFileName(path, true, index))) ++index;
  return index;
}

struct Recorder::File {
  std::unique_ptr<mcap::ByteSink> sink;
  std::unique_ptr<mcap::Writer> writer;
  std::vector<uint16_t> channel_of_topic;  // by topic id: its first writer's channel in this file
  std::map<std::pair<int, int>, uint16_t> channel_of_writer;  // (topic id, writer index >= 1)
  std::vector<uint16_t> schema_of_topic;   // by topic id, 0: none
  std::map<std::string, uint16_t> schema_ids;
  bool has_messages = false;
  int64_t first_log_time_ns = 0;
  uint64_t bytes_before = 0;  // complete records of the earlier files
};

Recorder::Recorder(RecorderOptions options, SinkFactory open_file)
    : options_(std::move(options)), open_file_(std::move(open_file)), file_(new File) {
  OpenFile();
  thread_ = std::thread([this] { Loop(); });
}

Recorder::~Recorder() { Stop(); }

int Recorder::AddTopic(const TopicToRecord& topic) {
  std::lock_guard<std::mutex> lock(mutex_);
  topics_.push_back(topic);
  counts_.push_back(TopicCounts{topic.topic});
  last_sequence_.emplace_back();
  wake_.notify_one();
  return static_cast<int>(topics_.size()) - 1;
}

bool Recorder::Offer(RecordedSample&& sample) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (sample.topic < 0 || static_cast<size_t>(sample.topic) >= topics_.size()) {
    throw std::invalid_argument("Recorder::Offer: unknown topic id " + std::to_string(sample.topic));
  }
  TopicCounts& counts = counts_[sample.topic];
  ++counts.offered;
  uint64_t& last = last_sequence_[sample.topic][sample.writer_guid];
  if (last != 0 && sample.writer_sequence > last + 1) counts.missed += sample.writer_sequence - last - 1;
  last = std::max(last, sample.writer_sequence);
  if (error_ || stop_ || totals_.queue_bytes + QueuedBytes(sample) > options_.queue_limit_bytes) {
    ++counts.dropped;
    return false;
  }
  totals_.queue_bytes += QueuedBytes(sample);
  totals_.queue_bytes_max = std::max(totals_.queue_bytes_max, totals_.queue_bytes);
  queue_.push_back(std::move(sample));
  wake_.notify_one();
  return true;
}

void Recorder::Tick(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  tick_ns_ = now_ns;
  wake_.notify_one();
}

void Recorder::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopped_) return;
    stopped_ = stop_ = true;
    wake_.notify_one();
  }
  thread_.join();
}

std::optional<std::string> Recorder::Error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

RecorderStats Recorder::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  RecorderStats s = totals_;
  s.topics = counts_;
  return s;
}

void Recorder::OpenFile() {
  int index = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    index = totals_.files;
  }
  auto sink = open_file_(index);
  auto writer = std::make_unique<mcap::Writer>(*sink, options_.writer);
  const uint64_t before = file_->writer ? file_->bytes_before + file_->writer->committed_bytes() : 0;
  file_->writer.reset();
  *file_ = File{};
  file_->sink = std::move(sink);
  file_->writer = std::move(writer);
  file_->bytes_before = before;
  std::lock_guard<std::mutex> lock(mutex_);
  ++totals_.files;
}

void Recorder::RegisterTopics() {
  while (true) {
    TopicToRecord t;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (file_->channel_of_topic.size() >= topics_.size()) return;
      t = topics_[file_->channel_of_topic.size()];
    }
    uint16_t schema = 0;
    if (!t.schema_name.empty()) {
      auto it = file_->schema_ids.find(t.schema_name);
      if (it == file_->schema_ids.end()) {
        it = file_->schema_ids.emplace(t.schema_name, file_->writer->AddSchema(t.schema_name, "omgidl", t.schema_text)).first;
      }
      schema = it->second;
    }
    file_->schema_of_topic.push_back(schema);
    file_->channel_of_topic.push_back(file_->writer->AddChannel(schema, t.topic, "cdr", Metadata(t)));
  }
}

// Each writer of a topic has its own channel, so that a replay has as many writers as the run had
// (a lockstep fusion_node waits for every camera's): the first writer's is registered with the
// topic, another's before its first message, with its index in the metadata.
uint16_t Recorder::ChannelOf(const RecordedSample& s) {
  std::vector<std::array<uint8_t, 16>>& writers = writers_of_topic_[static_cast<size_t>(s.topic)];
  const auto known = std::find(writers.begin(), writers.end(), s.writer_guid);
  const int index = static_cast<int>(known - writers.begin());
  if (known == writers.end()) writers.push_back(s.writer_guid);
  if (index == 0) return file_->channel_of_topic.at(static_cast<size_t>(s.topic));
  const auto key = std::make_pair(s.topic, index);
  auto it = file_->channel_of_writer.find(key);
  if (it == file_->channel_of_writer.end()) {
    TopicToRecord t;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      t = topics_[static_cast<size_t>(s.topic)];
    }
    t.channel.writer = index;
    if (!t.metadata.empty()) t.metadata["writer"] = std::to_string(index);
    const uint16_t schema = file_->schema_of_topic.at(static_cast<size_t>(s.topic));
    it = file_->channel_of_writer.emplace(key, file_->writer->AddChannel(schema, t.topic, "cdr", Metadata(t))).first;
  }
  return it->second;
}

void Recorder::WriteSample(const RecordedSample& s) {
  File& f = *file_;
  const bool too_big = options_.split_size_bytes != 0 &&
                       f.writer->SizeEstimate() + kMessageRecordOverhead + s.bytes.size() > options_.split_size_bytes;
  const bool too_long = options_.split_duration_ns != 0 && s.log_time_ns - f.first_log_time_ns >= options_.split_duration_ns;
  if (writers_of_topic_.size() <= static_cast<size_t>(s.topic)) writers_of_topic_.resize(static_cast<size_t>(s.topic) + 1);
  if (f.has_messages && (too_big || too_long)) {
    f.writer->Close();
    OpenFile();
    RegisterTopics();
  }
  if (!file_->has_messages) {
    file_->has_messages = true;
    file_->first_log_time_ns = s.log_time_ns;
  }
  mcap::Message m;
  m.channel_id = ChannelOf(s);
  m.sequence = static_cast<uint32_t>(s.writer_sequence);
  m.log_time_ns = static_cast<uint64_t>(std::max<int64_t>(0, s.log_time_ns));
  m.publish_time_ns = static_cast<uint64_t>(std::max<int64_t>(0, s.publish_time_ns));
  m.data = s.bytes.data();
  m.size = s.bytes.size();
  file_->writer->Write(m);
}

void Recorder::Fail(const std::string& error) {
  std::string message = error;
  try {
    file_->writer->Close();
    message += " (the file ends with its last complete chunk and its summary)";
  } catch (const std::exception& e) {
    message += " (the file ends with its last complete chunk; its summary could not be written: " + std::string(e.what()) + ")";
  }
  std::lock_guard<std::mutex> lock(mutex_);
  error_ = message;
}

void Recorder::Loop() {
  if (options_.writer_nice != 0) {
    // Best effort: a refusal (a container without the right) leaves the thread as it is.
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.writer_nice);
  }
  std::unique_lock<std::mutex> lock(mutex_);
  bool failed = false;
  while (true) {
    wake_.wait(lock, [&] {
      return stop_ || !queue_.empty() || tick_ns_.has_value() || file_->channel_of_topic.size() < topics_.size();
    });
    std::deque<RecordedSample> batch;
    batch.swap(queue_);
    const std::optional<int64_t> tick = tick_ns_;
    tick_ns_.reset();
    const bool stopping = stop_;
    lock.unlock();
    size_t written = 0;
    if (!failed) {
      try {
        RegisterTopics();
        for (; written < batch.size(); ++written) {
          RecordedSample& sample = batch[written];
          if (sample.serialize) sample.serialize(&sample.bytes);
          WriteSample(sample);
        }
        const auto open = file_->writer->OpenChunkStart();
        if (tick && open && *tick - static_cast<int64_t>(*open) >= options_.chunk_max_age_ns) file_->writer->FlushChunk();
        if (stopping) file_->writer->Close();
      } catch (const std::exception& e) {
        failed = true;
        Fail(e.what());
      }
    }
    lock.lock();
    for (size_t i = 0; i < batch.size(); ++i) {
      TopicCounts& c = counts_[batch[i].topic];
      if (i < written) {
        ++c.written;
        c.bytes += batch[i].bytes.size();
      } else {
        ++c.dropped;
      }
      totals_.queue_bytes -= QueuedBytes(batch[i]);
    }
    totals_.bytes_written = file_->bytes_before + file_->writer->committed_bytes();
    if (stopping && queue_.empty()) return;
  }
}

}  // namespace asparagus::recording
