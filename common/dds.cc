#include "common/dds.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "common/config.h"

namespace asparagus::dds {

void LoadProfiles(const std::vector<std::string>& files) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  for (const std::string& f : files) {
    if (factory->load_XML_profiles_file(f) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot load the Fast DDS profiles file '" + f + "'");
    }
  }
}

void LoadProfiles(const config::Dds& dds, const std::string& config_path) {
  std::vector<std::string> files;
  for (const std::string& f : dds.profiles_file()) files.push_back(ResolveConfigPath(config_path, f));
  LoadProfiles(files);
}

std::string SourceQosProfilesFile() { return ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml"; }

fdds::DomainParticipantQos ProfileParticipantQos() {
  // The transport file's profile, by name: the factory's default QoS does not follow files loaded
  // after its first use, and would silently fall back to the built-in transports.
  fdds::DomainParticipantQos qos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(kParticipantProfile, qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError(std::string("no participant profile '") + kParticipantProfile +
                   "' in the loaded Fast DDS XML files (load a transport file of deploy/dds/)");
  }
  return qos;
}

Participant::Participant(uint32_t domain_id, const std::string& name, fdds::DomainParticipantQos qos,
                         fdds::DomainParticipantListener* listener) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  qos.name(name);
  // Only discovery reaches the listener: every status goes to the entity's own listener.
  participant_ = factory->create_participant(domain_id, qos, listener, fdds::StatusMask::none());
  if (participant_ == nullptr) {
    throw DdsError("cannot create a DDS participant '" + name + "' in domain " + std::to_string(domain_id));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    factory->delete_participant(participant_);
    throw DdsError("cannot create the publisher or subscriber of participant '" + name + "'");
  }
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::GetTopic(const std::string& name, const fdds::TypeSupport& type) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  if (participant_->find_type(type.get_type_name()).empty() &&
      type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("cannot register type " + type.get_type_name());
  }
  fdds::Topic* topic = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw DdsError("cannot create topic " + name);
  topics_[name] = topic;
  return topic;
}

bool AcknowledgedWithin(fdds::DataWriter* writer, int64_t timeout_ns) {
  timeout_ns = std::max<int64_t>(0, timeout_ns);
  const eprosima::fastrtps::Duration_t timeout(static_cast<int32_t>(timeout_ns / 1'000'000'000),
                                               static_cast<uint32_t>(timeout_ns % 1'000'000'000));
  return writer->wait_for_acknowledgments(timeout) == ReturnCode_t::RETCODE_OK;
}

}  // namespace asparagus::dds
