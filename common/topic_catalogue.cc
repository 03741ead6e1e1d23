#include "common/topic_catalogue.h"

#include <stdexcept>

#include "common/topics.h"
#include "idl/idl_schemas.h"

namespace asparagus::dds {
namespace {

template <class TopicT>
CatalogueTopic Entry() {
  CatalogueTopic t;
  t.name = TopicT::kName;
  t.dds_type = typename TopicT::PubSubType().getName();
  t.idl_type = IdlTypeName(t.dds_type);
  t.qos_profile = TopicT::kProfile;
  const auto& schemas = idl::IdlSchemas();
  const auto it = schemas.find(t.idl_type);
  if (it == schemas.end()) {
    throw std::logic_error("topic " + t.name + ": no IDL text for its type " + t.idl_type +
                           " (expected in idl/ at <package>/msg/<Type>.idl)");
  }
  t.idl_schema = it->second;
  return t;
}

}  // namespace

const std::vector<CatalogueTopic>& TopicCatalogue() {
#define ASPARAGUS_CATALOGUE_ENTRY(Id, Type, name, profile) Entry<topics::Id>(),
  static const std::vector<CatalogueTopic> catalogue = {ASPARAGUS_TOPICS(ASPARAGUS_CATALOGUE_ENTRY)};
#undef ASPARAGUS_CATALOGUE_ENTRY
  return catalogue;
}

const CatalogueTopic* FindCatalogueTopic(const std::string& name) {
  for (const CatalogueTopic& t : TopicCatalogue()) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

std::string IdlTypeName(const std::string& dds_type) {
  const std::string marker = "::dds_::";
  const size_t at = dds_type.rfind(marker);
  if (at == std::string::npos || dds_type.back() != '_') return dds_type;
  return dds_type.substr(0, at) + "::" + dds_type.substr(at + marker.size(), dds_type.size() - at - marker.size() - 1);
}

}  // namespace asparagus::dds
