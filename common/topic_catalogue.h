// What a program that handles every topic without its C++ type (the recorder, replay) needs to know
// of each topic of common/topics.h: its DDS type name, its QoS profile and its IDL schema. Built from
// the ASPARAGUS_TOPICS list and the IDL texts generated from idl/ (idl/idl_schemas.h), so a topic
// added there is in the catalogue with nothing else to write.
#pragma once

#include <string>
#include <vector>

namespace asparagus::dds {

struct CatalogueTopic {
  std::string name;         // "rt/asparagus/ground_tiles"
  std::string dds_type;     // the type's name on the wire: "asparagus_msgs::msg::dds_::GroundTile_"
  std::string idl_type;     // its name in the IDL: "asparagus_msgs::msg::GroundTile"
  std::string qos_profile;  // writer and reader profile of deploy/dds/ (qos.xml, or the transport file): "ground_tiles"
  // The IDL that defines idl_type, self-contained and without preprocessor lines (MCAP `omgidl`).
  std::string idl_schema;
};

// Every topic of common/topics.h, in its order. Throws std::logic_error when a topic's type has no
// generated IDL text (its .idl is not at <package>/msg/<Type>.idl).
const std::vector<CatalogueTopic>& TopicCatalogue();
// The topic called `name`, or nullptr.
const CatalogueTopic* FindCatalogueTopic(const std::string& name);

// The IDL name of a ROS 2 DDS type name ("pkg::msg::dds_::Type_" -> "pkg::msg::Type"); other names
// unchanged.
std::string IdlTypeName(const std::string& dds_type);

}  // namespace asparagus::dds
