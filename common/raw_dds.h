// Any topic of the system without its C++ type: a sample is the bytes of its RTPS serialized
// payload, exactly as on the wire (the 4-byte encapsulation header, CDR / XCDR1 and endianness, then
// the CDR data). RawPubSubType registers under the real type name, unkeyed like every type of idl/,
// so raw endpoints match the typed ones of the nodes. WriterDiscovery reports the writers present.
// For the recorder and replay (recording/); node executables use the typed common/dds.h. A
// participant with typed endpoints of a type cannot have raw ones of it (one type per name): give
// raw endpoints their own participant.
#pragma once

#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "common/dds.h"
#include "common/endpoint_qos.h"
#include "common/time.h"

namespace asparagus::dds {

// One sample's serialized payload: bytes[0..3] the encapsulation header, then the CDR data. One
// received through a transport (another process) ends as its DATA submessage carried it,
// zero-padded to a multiple of 4 bytes; within one process it is handed over unpadded.
struct RawSample {
  std::vector<uint8_t> bytes;
};

// The TopicDataType of RawSample under any type name ("asparagus_msgs::msg::dds_::GroundTile_").
// Serialising copies the bytes as they are: a sample shorter than its 4-byte header is refused.
class RawPubSubType : public fdds::TopicDataType {
 public:
  explicit RawPubSubType(const std::string& type_name);
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override;
};

// Fast DDS QoS <-> EndpointQos (reliability, durability, history). Apply* keep every other policy
// of `qos` as it is.
EndpointQos ToEndpointQos(const fdds::DataWriterQos& qos);
void ApplyEndpointQos(const EndpointQos& e, fdds::DataWriterQos* qos);
void ApplyEndpointQos(const EndpointQos& e, fdds::DataReaderQos* qos);
// The QoS of the data_writer profile `profile` of the loaded XML files; throws DdsError when absent.
EndpointQos WriterProfileQos(Participant& participant, const std::string& profile);

// What a raw reader tells of each sample.
struct RawSampleInfo {
  TimeNs source_time_ns = 0;     // the writer's stamp (source timestamp)
  TimeNs reception_time_ns = 0;  // when this participant received it
  std::array<uint8_t, 16> writer_guid{};
  uint64_t sequence_number = 0;  // the writer's, from 1
};

// Reader of one topic under `type_name` with `qos` (history memory: preallocated with realloc, as
// the profiles of deploy/dds/qos.xml). `on_sample` runs on the middleware's thread for every valid
// sample; an exception from it is counted and logged (throttled), never reaching DDS.
class RawReader : private fdds::DataReaderListener {
 public:
  using Callback = std::function<void(RawSample&&, const RawSampleInfo&)>;
  RawReader(Participant& participant, const std::string& topic, const std::string& type_name, const EndpointQos& qos,
            Callback on_sample);
  ~RawReader() override;
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;

  int MatchedWriters() const;
  // Samples the middleware reported lost (never received from a best-effort writer).
  uint64_t LostSamples() const { return lost_.load(); }
  uint64_t CallbackFailures() const { return failures_.load(); }

 private:
  void on_data_available(fdds::DataReader* reader) override;
  void on_sample_lost(fdds::DataReader* reader, const fdds::SampleLostStatus& status) override;

  Participant& participant_;
  std::string topic_;
  Callback on_sample_;
  fdds::DataReader* reader_ = nullptr;
  std::atomic<uint64_t> lost_{0};
  std::atomic<uint64_t> failures_{0};
  Throttle throttle_{kNsPerSecond};
};

// Writer of one topic under `type_name` with `qos`.
class RawWriter {
 public:
  RawWriter(Participant& participant, const std::string& topic, const std::string& type_name, const EndpointQos& qos);
  ~RawWriter();
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  // Publishes one serialized payload (header included). False when the middleware refused it or
  // it is shorter than its header.
  bool Write(const uint8_t* bytes, size_t size);
  int MatchedReaders() const;
  // As Writer::WaitForAcknowledgments.
  bool WaitForAcknowledgments(int64_t timeout_ns) { return AcknowledgedWithin(writer_, timeout_ns); }
  fdds::DataWriter* get() const { return writer_; }

 private:
  Participant& participant_;
  fdds::DataWriter* writer_ = nullptr;
  RawSample sample_;  // reused: one copy per write, no allocation once grown
};

// A writer seen through discovery (SEDP). History is not part of what DDS discovery carries, so
// `qos.history` and `qos.depth` are left at their defaults here.
struct DiscoveredWriter {
  std::string topic;
  std::string type_name;
  std::array<uint8_t, 16> guid{};
  EndpointQos qos;
};

// The participant listener that reports writers as they are discovered. Give it to the
// Participant's constructor (discovery starts when the participant is created). `on_writer` runs
// on the middleware's discovery thread: it must not create DDS entities there (hand the writer to
// another thread); every writer seen is also kept in Writers().
class WriterDiscovery : public fdds::DomainParticipantListener {
 public:
  explicit WriterDiscovery(std::function<void(const DiscoveredWriter&)> on_writer = {});
  std::vector<DiscoveredWriter> Writers() const;

 private:
  void on_publisher_discovery(fdds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;

  std::function<void(const DiscoveredWriter&)> on_writer_;
  mutable std::mutex mutex_;
  std::vector<DiscoveredWriter> writers_;
};

}  // namespace asparagus::dds
