// Every IDL type of idl/ as one self-contained text without preprocessor lines (its includes
// inlined once, comments dropped): what MCAP's `omgidl` schema encoding asks for. Generated at build
// time by the C preprocessor (cmake/flatten_idl.cmake), never written by hand.
#pragma once

#include <map>
#include <string>

namespace asparagus::idl {

// IDL type name ("asparagus_msgs::msg::GroundTile", from the file asparagus_msgs/msg/GroundTile.idl)
// -> the flattened text that defines it and everything it uses.
const std::map<std::string, std::string>& IdlSchemas();

}  // namespace asparagus::idl
