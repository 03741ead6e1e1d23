#include "common/endpoint_qos.h"

namespace asparagus {
namespace {

constexpr const char* kReliability[] = {"best_effort", "reliable"};
constexpr const char* kDurability[] = {"volatile", "transient_local", "transient", "persistent"};
constexpr const char* kHistory[] = {"keep_last", "keep_all"};

template <class Enum, size_t N>
std::optional<Enum> Parse(const char* const (&names)[N], const std::string& s) {
  for (size_t i = 0; i < N; ++i) {
    if (s == names[i]) return static_cast<Enum>(i);
  }
  return std::nullopt;
}

}  // namespace

std::string ToString(EndpointQos::Reliability r) { return kReliability[static_cast<int>(r)]; }
std::string ToString(EndpointQos::Durability d) { return kDurability[static_cast<int>(d)]; }
std::string ToString(EndpointQos::History h) { return kHistory[static_cast<int>(h)]; }

std::optional<EndpointQos::Reliability> ParseReliability(const std::string& s) {
  return Parse<EndpointQos::Reliability>(kReliability, s);
}
std::optional<EndpointQos::Durability> ParseDurability(const std::string& s) {
  return Parse<EndpointQos::Durability>(kDurability, s);
}
std::optional<EndpointQos::History> ParseHistory(const std::string& s) { return Parse<EndpointQos::History>(kHistory, s); }

}  // namespace asparagus
