# camera_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(camera_node_config_proto camera_node_config.proto)
