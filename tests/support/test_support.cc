#include "tests/support/test_support.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <functional>
#include <thread>

#include "common/dds.h"

namespace asparagus::testing {

uint32_t TestDomainId() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "";
  const size_t h = std::hash<std::string>{}(name + "#" + std::to_string(getpid()));
  // Domains 1..230: 0 is the default of an operator's tools and demos.
  return 1 + static_cast<uint32_t>(h % 230);
}

void LoadSourceProfiles() {
  static const bool loaded = [] {
    dds::LoadProfiles({ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml",
                       ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml"});
    return true;
  }();
  (void)loaded;
}

bool WaitUntil(const std::function<bool()>& condition, std::chrono::milliseconds timeout,
               std::chrono::milliseconds period) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(period);
  }
  return true;
}

}  // namespace asparagus::testing
