// Runs the GigE tests in a network namespace of their own (127.0.0.1 .. 127.0.0.8 on lo), so the
// simulated cameras never meet other programs' cameras on this machine.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "sim/gige/camera_server.h"

int main(int argc, char** argv) {
  std::string error;
  if (!asparagus::sim::gige::EnterPrivateLoopback(8, &error)) {
    std::fprintf(stderr, "cannot make a private network for the GigE tests: %s\n", error.c_str());
    return 1;
  }
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
