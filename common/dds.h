// DDS plumbing for the node executables and the integration tests (never for the libraries):
// RAII participants, typed writers and readers whose QoS come from the Fast DDS XML profiles in
// deploy/dds/ (qos.xml for the topics; one transport file per kind of deployment).
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastcdr/exceptions/Exception.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/config/dds.pb.h"
#include "common/log.h"
#include "common/time.h"

namespace asparagus::dds {

namespace fdds = eprosima::fastdds::dds;

// A DDS entity that could not be created or configured; what() says which and why.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The participant profile every transport file of deploy/dds/ defines.
inline constexpr const char* kParticipantProfile = "asparagus_participant";

// Loads Fast DDS XML profile files into the process (QoS of the topics and the transport of the
// participants). Call before creating any Participant; a file that does not load throws.
void LoadProfiles(const std::vector<std::string>& files);
// The same for a node's `dds { profiles_file: ... }`, relative to its config file `config_path`.
void LoadProfiles(const config::Dds& dds, const std::string& config_path);

// deploy/dds/qos.xml of the source tree, for tests.
std::string SourceQosProfilesFile();

// The participant profile kParticipantProfile of the loaded XML files (a transport file); throws
// DdsError when none is loaded.
fdds::DomainParticipantQos ProfileParticipantQos();

// A DomainParticipant with one publisher and one subscriber; deletes every entity it created.
class Participant {
 public:
  // Joins `domain_id` (0..232) with ProfileParticipantQos(). `listener` (kept by the caller,
  // outliving the participant) hears discovery from the start, e.g. a WriterDiscovery.
  Participant(uint32_t domain_id, const std::string& name, fdds::DomainParticipantListener* listener = nullptr)
      : Participant(domain_id, name, ProfileParticipantQos(), listener) {}
  // With `qos` instead (a test's transport that loses datagrams, say).
  Participant(uint32_t domain_id, const std::string& name, fdds::DomainParticipantQos qos,
              fdds::DomainParticipantListener* listener = nullptr);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  fdds::DomainParticipant* get() const { return participant_; }
  fdds::Publisher* publisher() const { return publisher_; }
  fdds::Subscriber* subscriber() const { return subscriber_; }
  // The topic `name` of type `type`, created on first use; the type is registered once.
  fdds::Topic* GetTopic(const std::string& name, const fdds::TypeSupport& type);

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, fdds::Topic*> topics_;
};

// A message type of idl/ whose deserialize refuses bytes that do not decode (false: Fast DDS drops
// the sample) instead of letting Fast CDR's exception escape into the middleware's thread, which
// ends the process: the generated code catches only a buffer too short, not a bool byte other
// than 0 or 1 or an unknown encapsulation (found by fuzz/msg_fuzzer). Every typed endpoint uses it.
template <class PubSubType>
class CheckedPubSubType : public PubSubType {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

// Waits, at most `timeout_ns` (a negative one counts as 0), until every reliable reader of `writer`
// has acknowledged all it wrote; false on timeout.
bool AcknowledgedWithin(fdds::DataWriter* writer, int64_t timeout_ns);

// Writer of one topic. `TopicT` is a descriptor from common/topics.h (type, name, QoS profile).
template <class TopicT>
class Writer {
 public:
  using Sample = typename TopicT::PubSubType::type;

  // `profile`: the writer's QoS profile, the topic's unless a process picks another at run time
  // (camera_node's tiles by pacing, topics::GroundTilesLockstep).
  explicit Writer(Participant& participant, const char* profile = TopicT::kProfile) : participant_(participant) {
    fdds::Topic* topic =
        participant.GetTopic(TopicT::kName, fdds::TypeSupport(new CheckedPubSubType<typename TopicT::PubSubType>()));
    writer_ = participant.publisher()->create_datawriter_with_profile(topic, profile);
    if (writer_ == nullptr) {
      throw DdsError(std::string("cannot create a writer of ") + TopicT::kName + " with QoS profile '" + profile +
                     "' (is deploy/dds/qos.xml loaded?)");
    }
  }
  ~Writer() { participant_.publisher()->delete_datawriter(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // False when the middleware refused the sample (for example a full reliable history).
  bool Write(const Sample& sample) { return writer_->write(const_cast<Sample*>(&sample)); }
  int MatchedReaders() const {
    fdds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return status.current_count;
  }
  // Waits, at most `timeout_ns`, until every reliable reader has acknowledged all that was
  // written; false on timeout. A process calls it before it ends: a reader that lost a datagram
  // gets it again only from a writer that still lives.
  bool WaitForAcknowledgments(int64_t timeout_ns) { return AcknowledgedWithin(writer_, timeout_ns); }
  fdds::DataWriter* get() const { return writer_; }

 private:
  Participant& participant_;
  fdds::DataWriter* writer_ = nullptr;
};

// Before a process ends: waits until the reliable readers of each of `writers` (a Writer, a
// ProgressPublisher), in order, have acknowledged all they wrote, `timeout_ns` in all; false when
// some have not. The caller holds no lock its DDS callbacks take: the thread that would block on it
// also takes the acknowledgements.
template <class... Writers>
bool AwaitAcknowledgments(int64_t timeout_ns, Writers&... writers) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
  auto left = [&] { return std::chrono::nanoseconds(deadline - std::chrono::steady_clock::now()).count(); };
  bool all = true;
  ((all = writers.WaitForAcknowledgments(left()) && all), ...);  // the comma: one after the other
  return all;
}

// At the end of a node's run: AwaitAcknowledgments within a second, and a warning from `component`
// naming `what` ("progress, target or track") when some reader had not acknowledged everything.
template <class... Writers>
void AwaitAcknowledgmentsAtTheEnd(const char* component, const char* what, Writers&... writers) {
  if (!AwaitAcknowledgments(kNsPerSecond, writers...)) {
    LogWarn(component, "a reader had not acknowledged every ", what, " within 1 s of the end");
  }
}

// The same for writers known only at run time: `writers` holds pointers (or smart pointers) to them.
template <class Range>
bool AwaitAcknowledgmentsOfEach(int64_t timeout_ns, const Range& writers) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
  bool all = true;
  for (const auto& w : writers) {
    all = w->WaitForAcknowledgments(std::chrono::nanoseconds(deadline - std::chrono::steady_clock::now()).count()) && all;
  }
  return all;
}

// Reader of one topic, calling `on_sample` on the middleware's thread for every valid sample.
// An exception from the callback is caught, counted and logged (throttled); it never reaches DDS.
template <class TopicT>
class Reader : private fdds::DataReaderListener {
 public:
  using Sample = typename TopicT::PubSubType::type;
  using Callback = std::function<void(const Sample&, const fdds::SampleInfo&)>;

  // `profile`: the reader's QoS profile, the topic's unless a process picks another at run time
  // (fusion_node's tiles by pacing, topics::GroundTilesForFusion).
  Reader(Participant& participant, Callback on_sample, const char* profile = TopicT::kProfile)
      : participant_(participant), on_sample_(std::move(on_sample)) {
    fdds::Topic* topic =
        participant.GetTopic(TopicT::kName, fdds::TypeSupport(new CheckedPubSubType<typename TopicT::PubSubType>()));
    reader_ = participant.subscriber()->create_datareader_with_profile(topic, profile, this);
    if (reader_ == nullptr) {
      throw DdsError(std::string("cannot create a reader of ") + TopicT::kName + " with QoS profile '" + profile +
                     "' (is deploy/dds/qos.xml loaded?)");
    }
  }
  ~Reader() override {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  int MatchedWriters() const {
    fdds::SubscriptionMatchedStatus status;
    reader_->get_subscription_matched_status(status);
    return status.current_count;
  }
  uint64_t CallbackFailures() const { return failures_.load(); }

 private:
  void on_data_available(fdds::DataReader* reader) override {
    // The sample is kept from one call to the next: its sequences keep their capacity, so a large
    // sample (a 1.2 MB tile) is not allocated, zero-filled and paged in again at every take (issue
    // 36: 11% of fusion_node's CPU). A call while another runs (a second receive thread, or a
    // write in the callback that loops back to this reader) takes into a sample of its own.
    if (taking_.exchange(true)) {
      Sample own;
      TakeAll(reader, &own);
      return;
    }
    struct Release {
      std::atomic<bool>& flag;
      ~Release() { flag.store(false); }
    } release{taking_};
    TakeAll(reader, &sample_);
  }

  void TakeAll(fdds::DataReader* reader, Sample* sample) {
    fdds::SampleInfo info;
    while (reader->take_next_sample(sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      try {
        on_sample_(*sample, info);
      } catch (const std::exception& e) {
        failures_.fetch_add(1);
        uint64_t held = 0;
        if (throttle_.Allow(MonotonicNow(), &held)) {
          LogWarn(TopicT::kName, "sample handler failed: ", e.what(), " (", held, " more not shown)");
        }
      }
    }
  }

  Participant& participant_;
  Callback on_sample_;
  fdds::DataReader* reader_ = nullptr;
  Sample sample_;                    // taken into while `taking_`
  std::atomic<bool> taking_{false};
  std::atomic<uint64_t> failures_{0};
  Throttle throttle_{kNsPerSecond};
};

}  // namespace asparagus::dds
