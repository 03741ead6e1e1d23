// libFuzzer target: calib_node's state file (calib_node/node/state_file.h) as LoadState reads it:
// LoadCalibration of its text against the shipped rig. A refusal (Result's reason) is the expected
// answer to bad text; a crash, a sanitizer report or an exception is a bug.
#include <cstdint>
#include <string>

#include "calib_node/calibration.h"
#include "common/rig.h"
#include "fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const asparagus::config::Rig rig = asparagus::LoadRig(ASPARAGUS_SOURCE_DIR "/deploy/config/rig.pbtxt");
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto loaded = asparagus::calib::LoadCalibration(text, "calib_state.pbtxt", rig);
  if (!loaded.ok()) asparagus::fuzz::Refused(loaded.reason().c_str());
  return 0;
}
