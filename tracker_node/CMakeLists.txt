# tracker_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(tracker_node_config_proto tracker_node_config.proto)
