#include "recording/replay.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace asparagus::recording {

TimedPacer::TimedPacer(ReplayClock& clock, double rate) : clock_(clock), rate_(rate) {
  if (!(rate > 0) || !std::isfinite(rate)) throw std::invalid_argument("replay rate must be > 0, got " + std::to_string(rate));
}

void TimedPacer::Start(int64_t start_log_time_ns) {
  start_log_time_ns_ = start_log_time_ns;
  start_ns_ = clock_.Now();
}

bool TimedPacer::WaitFor(const ReplayMessage& m) {
  const double since_start = static_cast<double>(static_cast<int64_t>(m.message.log_time_ns) - start_log_time_ns_);
  return clock_.SleepUntil(start_ns_ + static_cast<int64_t>(std::llround(since_start / rate_)));
}

std::map<std::string, ChannelInfo> ReplayTopics(const std::vector<RecordingFile>& files,
                                                const std::vector<std::string>& topics) {
  std::map<std::string, ChannelInfo> all;
  for (const RecordingFile& f : files) {
    for (const auto& [id, channel] : f.summary.channels) {
      if (!all.count(channel.topic)) all.emplace(channel.topic, FromChannel(channel));
    }
  }
  if (topics.empty()) return all;
  std::map<std::string, ChannelInfo> chosen;
  for (const std::string& t : topics) {
    const auto it = all.find(t);
    if (it == all.end()) throw std::invalid_argument("the recording has no topic " + t);
    chosen.insert(*it);
  }
  return chosen;
}

std::map<WriterKey, ChannelInfo> ReplayWriters(const std::vector<RecordingFile>& files,
                                               const std::vector<std::string>& topics) {
  const std::map<std::string, ChannelInfo> chosen = ReplayTopics(files, topics);
  std::map<WriterKey, ChannelInfo> writers;
  for (const RecordingFile& f : files) {
    for (const auto& [id, channel] : f.summary.channels) {
      if (!chosen.count(channel.topic)) continue;
      ChannelInfo info = FromChannel(channel);
      writers.emplace(WriterKey{channel.topic, info.writer}, std::move(info));
    }
  }
  return writers;
}

namespace {

uint64_t FirstLogTime(const std::vector<RecordingFile>& files) {
  uint64_t first = std::numeric_limits<uint64_t>::max();
  for (const RecordingFile& f : files) {
    for (const mcap::ChunkIndex& c : f.summary.chunks) first = std::min(first, c.message_start_time_ns);
  }
  return first;
}

}  // namespace

ReplayResult Replay(const std::vector<RecordingFile>& files, const ReplayOptions& options, Pacer& pacer,
                    const std::function<void(const ReplayMessage& m)>& publish) {
  const std::map<std::string, ChannelInfo> topics = ReplayTopics(files, options.topics);
  ReplayResult result;
  const uint64_t first = FirstLogTime(files);
  if (first == std::numeric_limits<uint64_t>::max()) return result;  // no message at all
  const uint64_t start = first + static_cast<uint64_t>(std::max<int64_t>(0, options.start_offset_ns));
  do {
    pacer.Start(static_cast<int64_t>(start));
    uint64_t published_before = result.published;
    for (const RecordingFile& f : files) {
      mcap::MessageQuery query;
      query.start_time_ns = start;
      std::map<uint16_t, int> writer_of_channel;
      for (const auto& [id, channel] : f.summary.channels) {
        if (!topics.count(channel.topic)) continue;
        query.channels.insert(id);
        writer_of_channel[id] = FromChannel(channel).writer;
      }
      if (query.channels.empty()) continue;
      mcap::ReadMessages(*f.source, f.summary, query, [&](const mcap::Message& m) {
        const ReplayMessage out{f.summary.channels.at(m.channel_id).topic, writer_of_channel.at(m.channel_id), m};
        if (pacer.Skips(out)) {
          ++result.skipped;
          return true;
        }
        if (!pacer.WaitFor(out)) {
          result.stopped = true;
          return false;
        }
        publish(out);
        pacer.Published(out);
        ++result.published;
        return true;
      });
      if (result.stopped) return result;
    }
    if (!pacer.Finish()) {
      result.stopped = true;
      return result;
    }
    ++result.passes;
    if (result.published == published_before) break;  // nothing after the offset: looping would spin
  } while (options.loop);
  return result;
}

}  // namespace asparagus::recording
