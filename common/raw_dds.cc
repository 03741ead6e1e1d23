#include "common/raw_dds.h"

#include <algorithm>
#include <cstring>

namespace asparagus::dds {
namespace {

using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

constexpr uint32_t kEncapsulationBytes = 4;
// The first allocation of a sample's payload; larger samples grow it (PREALLOCATED_WITH_REALLOC).
constexpr uint32_t kInitialPayloadBytes = 4096;

std::array<uint8_t, 16> GuidBytes(const eprosima::fastrtps::rtps::GUID_t& guid) {
  std::array<uint8_t, 16> out{};
  std::memcpy(out.data(), guid.guidPrefix.value, 12);
  std::memcpy(out.data() + 12, guid.entityId.value, 4);
  return out;
}

EndpointQos FromPolicies(const fdds::ReliabilityQosPolicy& r, const fdds::DurabilityQosPolicy& d) {
  EndpointQos e;
  e.reliability = r.kind == fdds::RELIABLE_RELIABILITY_QOS ? EndpointQos::Reliability::kReliable
                                                           : EndpointQos::Reliability::kBestEffort;
  switch (d.kind) {
    case fdds::VOLATILE_DURABILITY_QOS: e.durability = EndpointQos::Durability::kVolatile; break;
    case fdds::TRANSIENT_LOCAL_DURABILITY_QOS: e.durability = EndpointQos::Durability::kTransientLocal; break;
    case fdds::TRANSIENT_DURABILITY_QOS: e.durability = EndpointQos::Durability::kTransient; break;
    case fdds::PERSISTENT_DURABILITY_QOS: e.durability = EndpointQos::Durability::kPersistent; break;
  }
  return e;
}

template <class Qos>
void Apply(const EndpointQos& e, Qos* qos) {
  qos->reliability().kind = e.reliability == EndpointQos::Reliability::kReliable ? fdds::RELIABLE_RELIABILITY_QOS
                                                                                 : fdds::BEST_EFFORT_RELIABILITY_QOS;
  switch (e.durability) {
    case EndpointQos::Durability::kVolatile: qos->durability().kind = fdds::VOLATILE_DURABILITY_QOS; break;
    case EndpointQos::Durability::kTransientLocal: qos->durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS; break;
    case EndpointQos::Durability::kTransient: qos->durability().kind = fdds::TRANSIENT_DURABILITY_QOS; break;
    case EndpointQos::Durability::kPersistent: qos->durability().kind = fdds::PERSISTENT_DURABILITY_QOS; break;
  }
  qos->history().kind = e.history == EndpointQos::History::kKeepAll ? fdds::KEEP_ALL_HISTORY_QOS
                                                                    : fdds::KEEP_LAST_HISTORY_QOS;
  qos->history().depth = e.depth;
  qos->endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
}

fdds::Topic* RawTopic(Participant& participant, const std::string& topic, const std::string& type_name) {
  // A participant holds one type per name: raw endpoints on a typed one would (de)serialize the
  // wrong C++ type.
  const fdds::TypeSupport registered = participant.get()->find_type(type_name);
  if (!registered.empty() && dynamic_cast<RawPubSubType*>(registered.get()) == nullptr) {
    throw DdsError("participant already uses the typed " + type_name + ": raw endpoints of " + topic +
                   " need a participant of their own");
  }
  return participant.GetTopic(topic, fdds::TypeSupport(new RawPubSubType(type_name)));
}

}  // namespace

RawPubSubType::RawPubSubType(const std::string& type_name) {
  setName(type_name.c_str());
  m_typeSize = kInitialPayloadBytes;
  m_isGetKeyDefined = false;
  // There is no type object to send: matching is by type name, as for the generated types.
  auto_fill_type_object(false);
  auto_fill_type_information(false);
}

bool RawPubSubType::serialize(void* data, SerializedPayload_t* payload) {
  const auto& bytes = static_cast<RawSample*>(data)->bytes;
  if (bytes.size() < kEncapsulationBytes || bytes.size() > payload->max_size) return false;
  std::memcpy(payload->data, bytes.data(), bytes.size());
  payload->length = static_cast<uint32_t>(bytes.size());
  payload->encapsulation = static_cast<uint16_t>((bytes[0] << 8) | bytes[1]);
  return true;
}

bool RawPubSubType::deserialize(SerializedPayload_t* payload, void* data) {
  auto& bytes = static_cast<RawSample*>(data)->bytes;
  bytes.assign(payload->data, payload->data + payload->length);
  return true;
}

std::function<uint32_t()> RawPubSubType::getSerializedSizeProvider(void* data) {
  return [data] { return static_cast<uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
}

void* RawPubSubType::createData() { return new RawSample(); }
void RawPubSubType::deleteData(void* data) { delete static_cast<RawSample*>(data); }
bool RawPubSubType::getKey(void*, InstanceHandle_t*, bool) { return false; }

EndpointQos ToEndpointQos(const fdds::DataWriterQos& qos) {
  EndpointQos e = FromPolicies(qos.reliability(), qos.durability());
  e.history = qos.history().kind == fdds::KEEP_ALL_HISTORY_QOS ? EndpointQos::History::kKeepAll
                                                               : EndpointQos::History::kKeepLast;
  e.depth = qos.history().depth;
  return e;
}

void ApplyEndpointQos(const EndpointQos& e, fdds::DataWriterQos* qos) { Apply(e, qos); }
void ApplyEndpointQos(const EndpointQos& e, fdds::DataReaderQos* qos) { Apply(e, qos); }

EndpointQos WriterProfileQos(Participant& participant, const std::string& profile) {
  fdds::DataWriterQos qos;
  if (participant.publisher()->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("no data_writer profile '" + profile + "' in the loaded Fast DDS XML files");
  }
  return ToEndpointQos(qos);
}

RawReader::RawReader(Participant& participant, const std::string& topic, const std::string& type_name,
                     const EndpointQos& qos, Callback on_sample)
    : participant_(participant), topic_(topic), on_sample_(std::move(on_sample)) {
  fdds::DataReaderQos reader_qos = participant.subscriber()->get_default_datareader_qos();
  ApplyEndpointQos(qos, &reader_qos);
  reader_ = participant.subscriber()->create_datareader(RawTopic(participant, topic, type_name), reader_qos, this);
  if (reader_ == nullptr) throw DdsError("cannot create a raw reader of " + topic + " (type " + type_name + ")");
}

RawReader::~RawReader() {
  reader_->set_listener(nullptr);
  participant_.subscriber()->delete_datareader(reader_);
}

int RawReader::MatchedWriters() const {
  fdds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return status.current_count;
}

void RawReader::on_data_available(fdds::DataReader* reader) {
  RawSample sample;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    RawSampleInfo raw;
    raw.source_time_ns = info.source_timestamp.to_ns();
    raw.reception_time_ns = info.reception_timestamp.to_ns();
    raw.writer_guid = GuidBytes(info.sample_identity.writer_guid());
    raw.sequence_number = info.sample_identity.sequence_number().to64long();
    try {
      on_sample_(std::move(sample), raw);
    } catch (const std::exception& e) {
      failures_.fetch_add(1);
      uint64_t held = 0;
      if (throttle_.Allow(MonotonicNow(), &held)) {
        LogWarn(topic_.c_str(), "raw sample handler failed: ", e.what(), " (", held, " more not shown)");
      }
    }
    sample.bytes.clear();
  }
}

void RawReader::on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) {
  lost_.store(static_cast<uint64_t>(status.total_count));
}

RawWriter::RawWriter(Participant& participant, const std::string& topic, const std::string& type_name,
                     const EndpointQos& qos)
    : participant_(participant) {
  fdds::DataWriterQos writer_qos = participant.publisher()->get_default_datawriter_qos();
  ApplyEndpointQos(qos, &writer_qos);
  writer_ = participant.publisher()->create_datawriter(RawTopic(participant, topic, type_name), writer_qos);
  if (writer_ == nullptr) throw DdsError("cannot create a raw writer of " + topic + " (type " + type_name + ")");
}

RawWriter::~RawWriter() { participant_.publisher()->delete_datawriter(writer_); }

bool RawWriter::Write(const uint8_t* bytes, size_t size) {
  if (size < kEncapsulationBytes) return false;
  sample_.bytes.assign(bytes, bytes + size);
  return writer_->write(&sample_);
}

int RawWriter::MatchedReaders() const {
  fdds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return status.current_count;
}

WriterDiscovery::WriterDiscovery(std::function<void(const DiscoveredWriter&)> on_writer)
    : on_writer_(std::move(on_writer)) {}

std::vector<DiscoveredWriter> WriterDiscovery::Writers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return writers_;
}

void WriterDiscovery::on_publisher_discovery(fdds::DomainParticipant*,
                                             eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
  DiscoveredWriter w;
  w.topic = info.info.topicName().to_string();
  w.type_name = info.info.typeName().to_string();
  w.guid = GuidBytes(info.info.guid());
  w.qos = FromPolicies(info.info.m_qos.m_reliability, info.info.m_qos.m_durability);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto same = [&](const DiscoveredWriter& x) { return x.guid == w.guid; };
    writers_.erase(std::remove_if(writers_.begin(), writers_.end(), same), writers_.end());
    if (info.status != Status::REMOVED_WRITER) writers_.push_back(w);
  }
  if (info.status == Status::DISCOVERED_WRITER && on_writer_) on_writer_(w);
}

}  // namespace asparagus::dds
