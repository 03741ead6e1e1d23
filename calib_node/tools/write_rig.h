// Writes a rig config as Protobuf text, for the calib tools that make one.
#pragma once

#include <google/protobuf/text_format.h>

#include <fstream>
#include <string>

#include "common/config/rig.pb.h"

namespace asparagus::calib::tools {

// False when the file cannot be written.
inline bool WriteRig(const config::Rig& rig, const std::string& path) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(rig, &text);
  std::ofstream out(path);
  return static_cast<bool>(out << text);
}

}  // namespace asparagus::calib::tools
