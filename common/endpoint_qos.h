// The QoS of a DDS endpoint that decides whether two endpoints match and what a late joiner gets:
// what a recording keeps of each writer and a replay gives its own writers. Plain data (no DDS), so
// libraries can carry it; common/raw_dds.h converts to and from Fast DDS.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace asparagus {

struct EndpointQos {
  enum class Reliability { kBestEffort, kReliable };
  enum class Durability { kVolatile, kTransientLocal, kTransient, kPersistent };
  enum class History { kKeepLast, kKeepAll };

  Reliability reliability = Reliability::kBestEffort;
  Durability durability = Durability::kVolatile;
  History history = History::kKeepLast;
  // Samples kept per instance (the topics are unkeyed: per writer) with kKeepLast; >= 1.
  int32_t depth = 1;

  bool operator==(const EndpointQos& o) const {
    return reliability == o.reliability && durability == o.durability && history == o.history && depth == o.depth;
  }
  bool operator!=(const EndpointQos& o) const { return !(*this == o); }
};

// DDS's names in lower case ("best_effort", "transient_local", "keep_last"), and back (nullopt for
// anything else).
std::string ToString(EndpointQos::Reliability r);
std::string ToString(EndpointQos::Durability d);
std::string ToString(EndpointQos::History h);
std::optional<EndpointQos::Reliability> ParseReliability(const std::string& s);
std::optional<EndpointQos::Durability> ParseDurability(const std::string& s);
std::optional<EndpointQos::History> ParseHistory(const std::string& s);

}  // namespace asparagus
