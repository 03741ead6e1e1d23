// A Cyclone DDS reader as rmw_cyclonedds makes one for a ROS 2 subscription: KEEP_LAST `depth`,
// the reliability given, XCDR1 only (the types of ros2_types.idl carry rosidl's names and no type
// information). For ros2_interop_test and ros2_listen.
#pragma once

#include <dds/dds.h>

#include <string>

namespace asparagus::ros2_interop {

// Discovery on the loopback with multicast, as in the test's and the main job's namespaces.
inline constexpr const char* kCycloneConfig =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\" multicast=\"true\"/>"
    "</Interfaces><AllowMulticast>true</AllowMulticast></General></Domain></CycloneDDS>";

// The reader, or a negative Cyclone return code; *type_name receives the topic's type name.
inline dds_entity_t RmwReader(dds_entity_t participant, const dds_topic_descriptor_t* type, const char* topic,
                              dds_reliability_kind_t reliability, std::string* type_name, int32_t depth = 10) {
  const dds_entity_t t = dds_create_topic(participant, type, topic, nullptr, nullptr);
  if (t < 0) return t;
  char name[128] = {};
  dds_get_type_name(t, name, sizeof name);
  *type_name = name;
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, reliability, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(qos, 1, xcdr1);
  const dds_entity_t r = dds_create_reader(participant, t, qos, nullptr);
  dds_delete_qos(qos);
  return r;
}

}  // namespace asparagus::ros2_interop
