# calib_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(calib_node_config_proto calib_node_config.proto)
